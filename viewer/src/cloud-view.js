// CloudView: draws the player's current frame with three.js.
//
// One preallocated streaming BufferGeometry holds the shown frame's quantised points as
// normalised integer attributes; the GPU dequantises them with two uniforms (the frame's box
// minimum and extent). Showing a new frame decodes its points (codec.js decodeFrame: Morton
// varints and palette colours, about 60 kB at 20,000 points) straight into the attribute arrays
// and uploads only that range (addUpdateRange + bufferSubData); blocks stay in memory as they
// were downloaded.
// Earlier, each block was one geometry uploaded whole (up to 30 frames, ~3.6 MB) the first time
// one of its frames was drawn: 11-18 ms frames at every block change (viewer benchmark).
// Nothing is allocated per frame: the buffers only grow (when a block with a larger frame
// arrives, in addBlock).
// The skeleton overlay is one preallocated LineSegments buffer. A frame without a cloud (a
// skeleton-only motion) is drawn with volume instead: BodyFigure's lit bones and joints.

import * as THREE from 'three';
import { BodyFigure } from './body-figure.js';
import { decodeFrame } from './codec.js';

const VERTEX = /* glsl */ `
uniform vec3 boxMin;
uniform vec3 boxExtent;
uniform float pointSize;
uniform float hasColor;
attribute vec3 color;
varying vec3 vColor;
void main() {
	vec3 p = boxMin + position * boxExtent;
	vec4 mv = modelViewMatrix * vec4( p, 1.0 );
	gl_Position = projectionMatrix * mv;
	gl_PointSize = pointSize / max( 0.1, - mv.z );
	// without captured colours: shade by depth in the frame's box (near the sensor = bright) and height
	vec3 shade = vec3( 0.62, 0.72, 0.9 ) * ( 1.25 - 0.75 * position.z ) * ( 0.8 + 0.25 * position.y );
	vColor = mix( shade, color, hasColor );
}`;

const FRAGMENT = /* glsl */ `
varying vec3 vColor;
void main() {
	vec2 c = gl_PointCoord - 0.5;
	if ( dot( c, c ) > 0.25 ) discard;
	gl_FragColor = vec4( vColor, 1.0 );
}`;

// a frame the sensor dropped: no points and no skeleton (all-zero joints)
function isEmptyFrame( b, local, jb, jlocal, J ) {

	if ( b && b.offsets[ local + 1 ] > b.offsets[ local ] ) return false;
	if ( ! jb ) return true;
	const j = jb.joints;
	for ( let k = jlocal * J * 3, end = k + J * 3; k < end; k ++ ) if ( j[ k ] !== 0 ) return false;
	return true;

}

export class CloudView {

	constructor( pkg, canvas ) {

		this.pkg = pkg;
		this.pointSize = 9.0; // on-screen point size at 1 m, pixels (scaled by the device pixel ratio)
		this.showSkeleton = false;
		this.renderer = new THREE.WebGLRenderer( { canvas, antialias: false, alpha: false, powerPreference: 'high-performance' } );
		this.renderer.setPixelRatio( Math.min( 2, globalThis.devicePixelRatio || 1 ) );
		this.renderer.setClearColor( 0x14161c, 1 );
		this.scene = new THREE.Scene();
		this.camera = new THREE.PerspectiveCamera( 45, 1, 0.05, 50 );
		this.figure = new THREE.Group(); // camera space of the capture (metres, y up)
		this.scene.add( this.figure );

		this.uniforms = {
			boxMin: { value: new THREE.Vector3() },
			boxExtent: { value: new THREE.Vector3() },
			pointSize: { value: this.pointSize },
			hasColor: { value: 0 },
		};
		this.material = new THREE.ShaderMaterial( { vertexShader: VERTEX, fragmentShader: FRAGMENT, uniforms: this.uniforms } );
		this.added = new Uint8Array( pkg.manifest.blocks.length ); // 1: the block may be drawn
		this.PositionType = pkg.bits > 8 ? Uint16Array : Uint8Array; // quantised coordinates
		this.capacity = 0; // points the streaming buffers hold
		this.shownBlock = - 1; // block and local frame whose points are in the buffers
		this.shownLocal = - 1;
		this.bufferCreations = 0; // streaming geometries made so far (tests: not one per frame)
		this.points = new THREE.Points( new THREE.BufferGeometry(), this.material );
		this.points.frustumCulled = false; // positions are quantised: three's bounding sphere would be wrong
		this.points.visible = false;
		this.figure.add( this.points );

		const bones = pkg.manifest.bones || [];
		this.bones = Int32Array.from( bones.flat() );
		this.skeletonPositions = new Float32Array( Math.max( 1, bones.length ) * 6 );
		const sg = new THREE.BufferGeometry();
		sg.setAttribute( 'position', new THREE.BufferAttribute( this.skeletonPositions, 3 ).setUsage( THREE.DynamicDrawUsage ) );
		this.skeleton = new THREE.LineSegments( sg, new THREE.LineBasicMaterial( { color: 0xffd24a, depthTest: false } ) );
		this.skeleton.frustumCulled = false;
		this.skeleton.renderOrder = 1;
		this.skeleton.visible = false;
		this.figure.add( this.skeleton );
		const head = ( pkg.manifest.joint_names || [] ).indexOf( 'Head' );
		this.body = new BodyFigure( bones, pkg.jointCount || ( pkg.manifest.joint_names || [] ).length, head );
		this.figure.add( this.body.group );
		this.hasFrame = false;
		this._compile();

	}

	// draw once with everything visible (no points yet, the skeleton folded to the origin): three
	// compiles a program and makes an object's GPU buffers the first time it is drawn, and waits
	// for the link status, which put ~10-25 ms into the first frame showing the skeleton
	_compile() {

		const p = this.points.visible;
		const s = this.skeleton.visible;
		const v = this.body.group.visible;
		this.points.visible = this.skeleton.visible = this.body.group.visible = true;
		this.renderer.render( this.scene, this.camera );
		this.points.visible = p;
		this.skeleton.visible = s;
		this.body.group.visible = v;

	}

	/** Prepare block `index` that has arrived for drawing (once): buffers large enough for its largest frame. */
	addBlock( index ) {

		const b = this.pkg.blocks[ index ];
		if ( ! b || this.added[ index ] || b.points === 0 ) return;
		let most = 0;
		for ( let f = 0; f < b.frames; f ++ ) most = Math.max( most, b.offsets[ f + 1 ] - b.offsets[ f ] );
		this.added[ index ] = 1;
		if ( most > this.capacity ) this._grow( most );

	}

	/** Forget block `index` (evicted from the package; added again when it comes back). */
	dropBlock( index ) {

		this.added[ index ] = 0;
		if ( this.shownBlock === index ) this.shownBlock = this.shownLocal = - 1;

	}

	// (re)make the streaming geometry for `points` points (with headroom), off the frame path
	_grow( points ) {

		const capacity = Math.ceil( points * 1.25 );
		const old = this.points.geometry;
		const g = new THREE.BufferGeometry();
		this.positionArray = new this.PositionType( capacity * 3 );
		this.colorArray = new Uint8Array( capacity * 3 );
		g.setAttribute( 'position', new THREE.BufferAttribute( this.positionArray, 3, true ).setUsage( THREE.DynamicDrawUsage ) );
		// uncoloured frames leave the colour attribute as it is: hasColor = 0 ignores it
		g.setAttribute( 'color', new THREE.BufferAttribute( this.colorArray, 3, true ).setUsage( THREE.DynamicDrawUsage ) );
		g.setDrawRange( 0, 0 );
		this.points.geometry = g;
		old.dispose();
		this.capacity = capacity;
		this.shownBlock = this.shownLocal = - 1;
		this.bufferCreations ++;

	}

	// decode the points of local frame f of block bi into the streaming buffers and mark that range for upload
	_stream( bi, f ) {

		const g = this.points.geometry;
		if ( bi === this.shownBlock && f === this.shownLocal ) return;
		const b = this.pkg.blocks[ bi ];
		const n = 3 * decodeFrame( b, f, this.positionArray, b.hasColors ? this.colorArray : null );
		const pa = g.attributes.position;
		pa.clearUpdateRanges();
		pa.addUpdateRange( 0, n );
		pa.needsUpdate = true;
		if ( b.hasColors ) {

			const ca = g.attributes.color;
			ca.clearUpdateRanges();
			ca.addUpdateRange( 0, n );
			ca.needsUpdate = true;

		}

		g.setDrawRange( 0, n / 3 );
		this.shownBlock = bi;
		this.shownLocal = f;

	}

	/** Show the frame the player points at: cloud from cloudRef, skeleton from jointRef. */
	showFrame( cloudRef, jointRef, world = null ) {

		if ( world ) {

			// the floor alignment of the transitions taken so far (column-major 4x4)
			this.figure.matrixAutoUpdate = false;
			this.figure.matrix.fromArray( world );
			this.figure.matrixWorldNeedsUpdate = true;

		}

		const added = cloudRef.block >= 0 && this.added[ cloudRef.block ] === 1;
		const b = cloudRef.block >= 0 ? this.pkg.blocks[ cloudRef.block ] : null;
		const jb0 = jointRef.block >= 0 ? this.pkg.blocks[ jointRef.block ] : null;
		if ( this.hasFrame && isEmptyFrame( b, cloudRef.local, jb0, jointRef.local, this.pkg.jointCount ) ) return; // a dropped frame: hold the last one
		if ( added && b ) {

			const f = cloudRef.local;
			this._stream( cloudRef.block, f );
			const o = f * 6;
			this.uniforms.boxMin.value.set( b.boxes[ o ], b.boxes[ o + 1 ], b.boxes[ o + 2 ] );
			this.uniforms.boxExtent.value.set( b.boxes[ o + 3 ], b.boxes[ o + 4 ], b.boxes[ o + 5 ] );
			this.uniforms.hasColor.value = b.hasColors ? 1 : 0;
			this.points.visible = true;

		} else {

			this.points.visible = false;

		}

		const jb = jointRef.block >= 0 ? this.pkg.blocks[ jointRef.block ] : null;
		const noCloud = ! this.points.visible;
		this.skeleton.visible = !! jb && this.showSkeleton;
		this.body.group.visible = !! jb && noCloud;
		if ( this.body.group.visible ) this.body.update( jb.joints, jointRef.local * this.pkg.jointCount * 3 );
		if ( this.skeleton.visible ) {

			const J = this.pkg.jointCount;
			const j = jb.joints;
			const base = jointRef.local * J * 3;
			const out = this.skeletonPositions;
			for ( let i = 0; i < this.bones.length; i ++ ) {

				const k = base + this.bones[ i ] * 3;
				out[ i * 3 ] = j[ k ];
				out[ i * 3 + 1 ] = j[ k + 1 ];
				out[ i * 3 + 2 ] = j[ k + 2 ];

			}

			this.skeleton.geometry.attributes.position.needsUpdate = true;

		}

		this.hasFrame = this.points.visible || this.skeleton.visible || this.body.group.visible;

	}

	/** Centre of the shown figure in the scene (box centre, or the hip joint without a cloud) into `out`. */
	frameCentre( cloudRef, jointRef, out ) {

		const b = cloudRef.block >= 0 ? this.pkg.blocks[ cloudRef.block ] : null;
		if ( b && b.points > 0 ) {

			const o = cloudRef.local * 6;
			out.set( b.boxes[ o ] + b.boxes[ o + 3 ] / 2, b.boxes[ o + 1 ] + b.boxes[ o + 4 ] / 2, b.boxes[ o + 2 ] + b.boxes[ o + 5 ] / 2 );

		} else {

			const jb = this.pkg.blocks[ jointRef.block ];
			const k = jointRef.local * this.pkg.jointCount * 3;
			out.set( jb.joints[ k ], jb.joints[ k + 1 ], jb.joints[ k + 2 ] );

		}

		this.figure.updateMatrixWorld();
		return out.applyMatrix4( this.figure.matrixWorld );

	}

	resize( width, height ) {

		this.renderer.setSize( width, height, false );
		this.camera.aspect = width / Math.max( 1, height );
		this.camera.updateProjectionMatrix();
		this.uniforms.pointSize.value = this.pointSize * this.renderer.getPixelRatio() * Math.max( 0.6, height / 900 );

	}

	render() {

		this.renderer.render( this.scene, this.camera );

	}

	dispose() {

		this.points.geometry.dispose();
		this.skeleton.geometry.dispose();
		this.body.dispose();
		this.material.dispose();
		this.renderer.dispose();

	}

}

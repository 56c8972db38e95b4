// MotionView: plays one stored motion of the library in 3D (the arrays of GET /motions/{id}/frames,
// npz.js), or shows the newest live frame of a take, drawn by the tablet viewer's own modules: the
// arrays become a one-motion viewer package (motion-package.js), the viewer's ViewerPackage keeps
// its block and the viewer's CloudView draws it — the cloud with the skeleton over it, or, without
// a cloud, BodyFigure's lit body — so the library shows a take as a tablet would. The editor adds
// what a tablet has not: orbit controls and a floor grid under the figure.

import { GridHelper, Vector3 } from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { ViewerPackage } from 'kinegraph-player';
import { CloudView } from 'kinegraph-cloud-view';
import { motionPackage } from './motion-package.js';

const _centre = new Vector3();

export class MotionView {

	constructor( canvas ) {

		this.canvas = canvas;
		this.view = null; // CloudView of the shown package (one per package; live frames reuse it)
		this.pkg = null;
		this.controls = null;
		this.grid = new GridHelper( 6, 12, 0x3a4050, 0x262a35 );
		this.frame = 0;
		this.frames = 0;
		this.fps = 30;
		this.playing = false;
		this.live = false;
		this.onFrame = null; // (frame) after each shown frame
		this._size = '';
		this._raf = 0;
		this._last = 0;
		this._tick = this._tick.bind( this );

	}

	/**
	 * @param {object} a arrays: joints {shape (F, J, 3), data}, valid, optional points (P, 3),
	 *   point_offsets (F + 1), colors, joint_names, joint_set (motionPackage)
	 * @param {number} fps frame rate of the motion
	 * @param {boolean} [keepCamera] leave the camera where the user put it
	 * @param {object} [about] `id`, `name`, `jointSet` of the motion (motionPackage)
	 */
	setMotion( a, fps, keepCamera = false, about = {} ) {

		this.stop();
		const { manifest, bytes } = motionPackage( a, { fps, ...about } );
		this.live = false;
		this._show( manifest, bytes, keepCamera );
		this._aim( a, keepCamera );
		this.showFrame( this._firstValid( a ) );

	}

	/**
	 * Show one live frame (GET /captures/{id}/preview): joints (J, 3) and cloud points (P, 3) as
	 * nested lists, `valid`, `jointSet`. The camera is aimed at the first frame only; later frames
	 * replace the one block of the same package (no new renderer twice a second).
	 */
	setLive( joints, points, { valid = true, jointSet } = {} ) {

		const J = joints.length;
		const P = points.length;
		const a = {
			joints: { shape: [ 1, J, 3 ], data: Float32Array.from( joints.flat() ) },
			valid: { shape: [ 1 ], data: [ valid ? 1 : 0 ] },
			points: P ? { shape: [ P, 3 ], data: Float32Array.from( points.flat() ) } : null,
			point_offsets: P ? { shape: [ 2 ], data: [ 0, P ] } : null,
		};
		const { manifest, bytes } = motionPackage( a, { fps: 30, id: 'live', jointSet } );
		if ( this.live && this.view && this.pkg.jointCount === J ) {

			this.pkg.manifest.blocks[ 0 ] = manifest.blocks[ 0 ]; // its size and sections: the block is checked against them
			this.view.dropBlock( 0 );
			this.pkg.setBlock( 0, bytes );
			this.view.addBlock( 0 );

		} else {

			const first = ! this.view;
			this._show( manifest, bytes, ! first );
			if ( first ) this._aim( a, false );
			this.live = true;

		}

		this.showFrame( 0 );

	}

	// a new package and its CloudView on the canvas (the last one disposed, its camera kept if asked)
	_show( manifest, bytes, keepCamera ) {

		const pkg = new ViewerPackage( manifest );
		pkg.setBlock( 0, bytes );
		const old = this.view;
		const eye = old && keepCamera ? [ old.camera.position.clone(), this.controls.target.clone() ] : null;
		if ( old ) {

			old.scene.remove( this.grid );
			this.controls.dispose();
			old.dispose();

		}

		const view = new CloudView( pkg, this.canvas );
		view.showSkeleton = true;
		view.addBlock( 0 );
		view.scene.add( this.grid );
		this.controls = new OrbitControls( view.camera, this.canvas );
		if ( eye ) {

			view.camera.position.copy( eye[ 0 ] );
			this.controls.target.copy( eye[ 1 ] );
			this.controls.update();

		}

		this.controls.addEventListener( 'change', () => this.playing || this.render() ); // a paused or live view redraws when turned
		this.view = view;
		this.pkg = pkg;
		this.fps = pkg.fps;
		this.frames = manifest.motions[ 0 ].frames;
		this._size = '';

	}

	_firstValid( a ) {

		let f0 = 0;
		while ( a.valid && f0 < this.frames - 1 && ! a.valid.data[ f0 ] ) f0 ++;
		return f0;

	}

	// look at the mean joint of the first valid frame, the grid under its lowest joint
	_aim( a, keepCamera ) {

		if ( keepCamera ) return;
		const [ , J ] = a.joints.shape;
		const j = a.joints.data;
		const base = this._firstValid( a ) * J * 3;
		_centre.set( 0, 0, 0 );
		let floor = Infinity;
		for ( let k = 0; k < J; k ++ ) {

			_centre.x += j[ base + k * 3 ] / J;
			_centre.y += j[ base + k * 3 + 1 ] / J;
			_centre.z += j[ base + k * 3 + 2 ] / J;
			floor = Math.min( floor, j[ base + k * 3 + 1 ] );

		}

		this.grid.position.set( _centre.x, floor, _centre.z );
		this.view.camera.position.set( _centre.x, _centre.y + 0.3, _centre.z - 3.4 );
		this.controls.target.copy( _centre );
		this.controls.update();

	}

	showFrame( f ) {

		this.frame = f;
		const ref = { block: 0, local: f };
		this.view.showFrame( ref, ref );
		this.render();
		if ( this.onFrame ) this.onFrame( f );

	}

	play() {

		if ( this.playing || ! this.frames ) return;
		this.playing = true;
		this._last = performance.now();
		this._raf = requestAnimationFrame( this._tick );

	}

	stop() {

		this.playing = false;
		cancelAnimationFrame( this._raf );

	}

	_tick( now ) {

		if ( ! this.playing ) return;
		const n = Math.floor( ( now - this._last ) * this.fps / 1000 );
		if ( n > 0 ) {

			this._last += n * 1000 / this.fps;
			this.showFrame( ( this.frame + n ) % this.frames );

		} else {

			this.render(); // the camera may have moved

		}

		this._raf = requestAnimationFrame( this._tick );

	}

	render() {

		const c = this.canvas;
		const w = c.clientWidth || 320;
		const h = c.clientHeight || 240;
		if ( this._size !== `${ w }x${ h }` ) {

			this.view.resize( w, h );
			this._size = `${ w }x${ h }`;

		}

		this.view.render();

	}

	dispose() {

		this.stop();
		if ( ! this.view ) return;
		this.controls.dispose();
		this.view.dispose();
		this.view = this.pkg = null;

	}

}

// BodyFigure: a skeleton drawn with volume, for motions without a cloud (issue 15).
//
// A one-pixel line skeleton is all but invisible on a tablet across a room; this draws each bone
// as a lit cylinder and each joint as a sphere (the head larger), two InstancedMeshes whose
// matrices are rewritten per frame from preallocated vectors (nothing is allocated per frame).
// A joint the sensor did not report (an all-zero row) and the bones touching it are hidden
// (scaled to zero), never drawn to the camera's origin.

import * as THREE from 'three';

const BONE_RADIUS = 0.035; // metres: about an adult forearm's half-thickness
const JOINT_RADIUS = 0.05;
const HEAD_RADIUS = 0.1;
const COLOR = 0x9fb8e6; // the cloud shader's facing colour, so a body looks alike with and without a cloud

const _a = new THREE.Vector3();
const _b = new THREE.Vector3();
const _d = new THREE.Vector3();
const _s = new THREE.Vector3();
const _q = new THREE.Quaternion();
const _m = new THREE.Matrix4();
const _up = new THREE.Vector3( 0, 1, 0 );
const _zero = new THREE.Matrix4().makeScale( 0, 0, 0 );

export class BodyFigure {

	/**
	 * @param {number[][]} bones pairs of joint indices
	 * @param {number} jointCount joints per frame
	 * @param {number} headIndex joint drawn larger (-1: none)
	 */
	constructor( bones, jointCount, headIndex = - 1 ) {

		this.bones = bones;
		this.jointCount = jointCount;
		this.headIndex = headIndex;
		this.group = new THREE.Group();
		this.group.visible = false;
		const material = new THREE.MeshLambertMaterial( { color: COLOR } );
		this.material = material;
		const cyl = new THREE.CylinderGeometry( 1, 1, 1, 12, 1, true ); // unit radius and height, along y
		const ball = new THREE.SphereGeometry( 1, 16, 12 );
		this.boneMesh = new THREE.InstancedMesh( cyl, material, Math.max( 1, bones.length ) );
		this.jointMesh = new THREE.InstancedMesh( ball, material, Math.max( 1, jointCount ) );
		for ( const m of [ this.boneMesh, this.jointMesh ] ) {

			m.instanceMatrix.setUsage( THREE.DynamicDrawUsage );
			m.frustumCulled = false; // the instances move every frame; the mesh's own bounds would be stale
			this.group.add( m );

		}

		this.group.add( new THREE.HemisphereLight( 0xffffff, 0x30343c, 2.2 ) );
		const sun = new THREE.DirectionalLight( 0xffffff, 1.6 );
		sun.position.set( 1, 2, - 1 ); // from above, on the sensor's side (the camera looks along +z)
		this.group.add( sun );
		this.hidden = new Uint8Array( jointCount ); // per frame: 1 = joint not reported

	}

	/** Pose the figure from joints[base .. base + 3 J) (metres, the capture's camera space). */
	update( joints, base ) {

		const J = this.jointCount;
		for ( let i = 0; i < J; i ++ ) {

			const k = base + i * 3;
			const x = joints[ k ], y = joints[ k + 1 ], z = joints[ k + 2 ];
			const missing = x === 0 && y === 0 && z === 0;
			this.hidden[ i ] = missing ? 1 : 0;
			if ( missing ) {

				this.jointMesh.setMatrixAt( i, _zero );
				continue;

			}

			const r = i === this.headIndex ? HEAD_RADIUS : JOINT_RADIUS;
			_m.makeScale( r, r, r ).setPosition( x, y, z );
			this.jointMesh.setMatrixAt( i, _m );

		}

		for ( let i = 0; i < this.bones.length; i ++ ) {

			const p = this.bones[ i ][ 0 ];
			const c = this.bones[ i ][ 1 ];
			if ( this.hidden[ p ] || this.hidden[ c ] ) {

				this.boneMesh.setMatrixAt( i, _zero );
				continue;

			}

			_a.fromArray( joints, base + p * 3 );
			_b.fromArray( joints, base + c * 3 );
			_d.subVectors( _b, _a );
			const len = _d.length();
			if ( len < 1e-6 ) {

				this.boneMesh.setMatrixAt( i, _zero );
				continue;

			}

			_q.setFromUnitVectors( _up, _d.multiplyScalar( 1 / len ) );
			_s.set( BONE_RADIUS, len, BONE_RADIUS );
			_m.compose( _a.add( _b ).multiplyScalar( 0.5 ), _q, _s );
			this.boneMesh.setMatrixAt( i, _m );

		}

		this.boneMesh.instanceMatrix.needsUpdate = true;
		this.jointMesh.instanceMatrix.needsUpdate = true;

	}

	dispose() {

		this.boneMesh.geometry.dispose();
		this.jointMesh.geometry.dispose();
		this.material.dispose();
		this.boneMesh.dispose();
		this.jointMesh.dispose();

	}

}

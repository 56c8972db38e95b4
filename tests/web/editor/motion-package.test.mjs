// The library preview's transcoding (frontend/src/motion-package.js) without a browser: a motion's
// npz as numpy writes it, read by npz.js, made a one-motion viewer package, read back by the
// format's reference decoder (kinegraph.motion.io.viewer_package.decode_package) and by the viewer's own
// ViewerPackage; its bone table against kinegraph.motion.joints; refusals that name the problem;
// and that the editor has no renderer of its own.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseNpz } from '../../../frontend/src/npz.js';
import { JOINT_SETS, motionPackage } from '../../../frontend/src/motion-package.js';
import { ViewerPackage } from '../../../viewer/src/viewer-package.js';

const REPO = resolve( dirname( fileURLToPath( import.meta.url ) ), '../../..' );

function python( code, ...args ) {

	const py = spawnSync( join( REPO, '.venv/bin/python' ), [ '-c', code, ...args ], { maxBuffer: 1 << 26 } );
	assert.equal( py.status, 0, String( py.stderr ) );
	return py.stdout;

}

// four frames of a 20-joint figure, the second not tracked, 5/0/7/3 cloud points with colours,
// stored from point 0 and (a later page of the frames route) from point 4 on
const MAKE = `
import io, sys, numpy as np
from kinegraph.motion.joints import KINECT_V1_NAMES
rng = np.random.default_rng(7)
counts = [5, 0, 7, 3]
pts = (rng.normal(size=(sum(counts), 3)) * [0.4, 0.9, 0.3] + [0.1, 1.0, 2.5]).astype(np.float32)
b = io.BytesIO()
np.savez(b, joints=rng.normal(size=(4, 20, 3)).astype(np.float32), valid=np.array([True, False, True, True]),
         points=pts, point_offsets=np.cumsum([0] + counts).astype(np.int64),
         colors=rng.integers(0, 256, size=(sum(counts), 3), dtype=np.uint8),
         joint_set=np.array("kinect_v1"), joint_names=np.array(KINECT_V1_NAMES))
sys.stdout.buffer.write(b.getvalue())
`;

// decode the package in DIR with the reference decoder and compare it with the npz the arrays came from
const CHECK = `
import json, sys, pathlib, numpy as np
from kinegraph.motion.io.viewer_package import decode_package
d = pathlib.Path(sys.argv[1])
files = {p.name: p.read_bytes() for p in d.iterdir() if p.name != "source.npz"}
pkg = decode_package(files)
z = np.load(d / "source.npz")
b = pkg["blocks"][0]
first = int(sys.argv[2])
off = z["point_offsets"]
pts = z["points"][off[first]:]
ext = b["boxes"][:, 1]
# each axis's error in steps of that axis (box extent / 65535)
err = [float((np.abs(b["positions"][b["offsets"][f]:b["offsets"][f + 1]] - pts[off[first + f] - off[first]:off[first + f + 1] - off[first]])
        / np.maximum(ext[f], 1e-9) * 65535).max(initial=0)) for f in range(len(b["offsets"]) - 1)]
joints = z["joints"][first:].copy()
joints[~z["valid"][first:]] = 0
print(json.dumps({"offsets": b["offsets"].tolist(), "error_steps": max(err),
                  "joints": bool(np.array_equal(b["joints"], joints)),
                  "colors": bool(np.array_equal(b["colors"], z["colors"][off[first]:])),
                  "names": pkg["manifest"]["joint_names"] == list(z["joint_names"])}))
`;

function sliceFrames( a, first ) {

	// the arrays of frames first.. as the frames route answers a later page: point_offsets not from 0
	const J = a.joints.shape[ 1 ];
	const F = a.joints.shape[ 0 ] - first;
	return {
		...a,
		joints: { shape: [ F, J, 3 ], data: a.joints.data.subarray( first * J * 3 ) },
		valid: { shape: [ F ], data: a.valid.data.subarray( first ) },
		point_offsets: { shape: [ F + 1 ], data: a.point_offsets.data.subarray( first ) },
	};

}

test( 'a library motion becomes a viewer package the reference decoder and ViewerPackage read: points within half a 16-bit step, joints, colours', () => {

	const npz = python( MAKE );
	const arrays = parseNpz( new Uint8Array( npz ) );
	for ( const first of [ 0, 2 ] ) {

		const { manifest, bytes } = motionPackage( sliceFrames( arrays, first ), { fps: 30, id: 'm1', name: 'arm raise' } );
		const dir = mkdtempSync( join( tmpdir(), 'kinegraph-motion-package-' ) );
		try {

			writeFileSync( join( dir, 'manifest.json' ), JSON.stringify( manifest ) );
			writeFileSync( join( dir, manifest.blocks[ 0 ].file ), bytes );
			writeFileSync( join( dir, 'source.npz' ), npz );
			const r = JSON.parse( String( python( CHECK, dir, String( first ) ) ) );
			assert.deepEqual( r.offsets, first === 0 ? [ 0, 5, 5, 12, 15 ] : [ 0, 7, 10 ] );
			assert.ok( r.error_steps > 0 && r.error_steps <= 0.55, `quantisation error ${ r.error_steps } steps of its axis, at most half a step (and float32 rounding)` );
			assert.ok( r.joints, 'joints as stored, all zero on the untracked frame' );
			assert.ok( r.colors, 'colours as stored' );
			assert.ok( r.names, 'joint names as stored' );

		} finally {

			rmSync( dir, { recursive: true, force: true } );

		}

		const pkg = new ViewerPackage( manifest );
		pkg.setBlock( 0, bytes );
		assert.equal( pkg.jointCount, 20 );
		assert.equal( pkg.bits, 16 );
		assert.deepEqual( Array.from( pkg.frameBlock[ 0 ] ), Array( 4 - first ).fill( 0 ) );
		assert.deepEqual( Array.from( pkg.frameLocal[ 0 ] ), [ 0, 1, 2, 3 ].slice( 0, 4 - first ) );
		assert.ok( pkg.motionReady( 0 ) );
		assert.deepEqual( manifest.bones, JOINT_SETS.kinect_v1.bones );

	}

} );

test( 'a skeleton-only motion and a live frame: no cloud section, bones by joint set', () => {

	const joints = { shape: [ 2, 20, 3 ], data: new Float32Array( 120 ).fill( 0.5 ) };
	const { manifest, bytes } = motionPackage( { joints }, { fps: 30 } );
	assert.equal( manifest.blocks[ 0 ].points, 0 );
	assert.equal( manifest.motions[ 0 ].has_cloud, false );
	assert.deepEqual( manifest.bones, JOINT_SETS.kinect_v1.bones, '20 joints without a joint set: the stored format\'s default, Kinect v1' );
	assert.equal( manifest.joint_names[ 3 ], 'Head' );
	new ViewerPackage( manifest ).setBlock( 0, bytes );
	const nite = motionPackage( { joints: { shape: [ 1, 15, 3 ], data: new Float32Array( 45 ) } }, { fps: 30, jointSet: 'nite' } );
	assert.deepEqual( nite.manifest.bones, [], 'as the tablet package: bones for Kinect v1 only' );
	assert.equal( nite.manifest.joint_names.length, 15 );

} );

test( 'the bone and joint table is kinegraph.motion.joints\'s', () => {

	const py = JSON.parse( String( python( 'import json; from kinegraph.motion.joints import KINECT_V1_NAMES, KINECT_V1_BONES; print(json.dumps([KINECT_V1_NAMES, KINECT_V1_BONES]))' ) ) );
	assert.deepEqual( JOINT_SETS.kinect_v1.names, py[ 0 ] );
	assert.deepEqual( JOINT_SETS.kinect_v1.bones, py[ 1 ] );

} );

test( 'bad arrays are refused with what is wrong', () => {

	const joints = { shape: [ 2, 20, 3 ], data: new Float32Array( 120 ) };
	const points = { shape: [ 3, 3 ], data: new Float32Array( 9 ) };
	assert.throws( () => motionPackage( { joints: { shape: [ 2, 20 ], data: new Float32Array( 40 ) } }, { fps: 30 } ), /joints must be \(frames, joints, 3\), got \[2,20\]/ );
	assert.throws( () => motionPackage( { joints: { shape: [ 2, 20, 3 ], data: new Float32Array( 100 ) } }, { fps: 30 } ), /joints holds 100 values.*says 120/ );
	assert.throws( () => motionPackage( { joints }, { fps: 0 } ), /fps must be a positive number, got 0/ );
	assert.throws( () => motionPackage( { joints, valid: { shape: [ 3 ], data: [ 1, 1, 1 ] } }, { fps: 30 } ), /valid has 3 entries for 2 frames/ );
	assert.throws( () => motionPackage( { joints, points, point_offsets: { shape: [ 2 ], data: [ 0, 3 ] } }, { fps: 30 } ), /point_offsets has 2 entries for 2 frames \(needs 3\)/ );
	assert.throws( () => motionPackage( { joints, points, point_offsets: { shape: [ 3 ], data: [ 0, 2, 1 ] } }, { fps: 30 } ), /point_offsets decrease at frame 1 \(2 then 1\)/ );
	assert.throws( () => motionPackage( { joints, points, point_offsets: { shape: [ 3 ], data: [ 0, 2, 4 ] } }, { fps: 30 } ), /point_offsets reach point 4, the cloud has 3/ );
	assert.throws( () => motionPackage( { joints, points, point_offsets: { shape: [ 3 ], data: [ 0, 1, 3 ] }, colors: { shape: [ 2, 3 ], data: new Uint8Array( 6 ) } }, { fps: 30 } ), /colors has 6 values for 3 points/ );
	const nan = { shape: [ 3, 3 ], data: Float32Array.from( [ 0, 0, 0, 0, NaN, 0, 1, 1, 1 ] ) };
	assert.throws( () => motionPackage( { joints, points: nan, point_offsets: { shape: [ 3 ], data: [ 0, 1, 3 ] } }, { fps: 30 } ), /cloud point 1 \(frame 1\) is not a finite number/ );

} );

test( 'one renderer: no editor module makes a WebGL renderer of its own; the previews draw with the viewer\'s CloudView', () => {

	const src = join( REPO, 'frontend/src' );
	const own = readdirSync( src ).filter( ( f ) => f.endsWith( '.js' ) && /WebGLRenderer/.test( readFileSync( join( src, f ), 'utf8' ) ) );
	assert.deepEqual( own, [] );
	const drawing = readdirSync( src ).filter( ( f ) => /from 'kinegraph-cloud-view'/.test( readFileSync( join( src, f ), 'utf8' ) ) ).sort();
	assert.deepEqual( drawing, [ 'animation-preview.js', 'motion-view.js', 'splice-preview.js' ] );

} );

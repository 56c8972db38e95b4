// motionPackage: one library motion (the arrays of GET /motions/{id}/frames, read by npz.js) or one
// live frame of a take (GET /captures/{id}/preview) as a one-motion viewer package
// (backend/docs/viewer-package.md: manifest.json and one block, raw 16-bit positions, rgb8
// colours), so the editor's library and kiosk previews are decoded and drawn by the tablet
// viewer's own ViewerPackage and CloudView (motion-view.js) instead of a renderer of their own.
//
// Pure (no DOM, no three.js). Why the frames are transcoded here and not fetched as a package:
// packages exist only for built versions (GET /animations/{id}/package/...), a library motion is
// in none, and the frames route's JSON form is 3 to 5 times the npz on clouds (backend/docs/editor.md,
// "Library preview").
//
// 16 bits a coordinate (not the tablet's 8-bit Morton coding): a step of box_extent / 65535, under
// 0.03 mm for a person-sized box, so the preview shows the stored cloud, not a coarser one.

const BITS = 16;
const TOP = ( 1 << BITS ) - 1;
const ALIGN = 4; // section offsets are multiples of 4 (viewer-package.md)

//: the joint sets whose bones the previews draw, as kinegraph.motion.joints (KINECT_V1_NAMES,
//: KINECT_V1_BONES); like the tablet package (motion/io/viewer_package), other sets get no bones
export const JOINT_SETS = {
	kinect_v1: {
		names: [
			'HipCenter', 'Spine', 'ShoulderCenter', 'Head',
			'ShoulderLeft', 'ElbowLeft', 'WristLeft', 'HandLeft',
			'ShoulderRight', 'ElbowRight', 'WristRight', 'HandRight',
			'HipLeft', 'KneeLeft', 'AnkleLeft', 'FootLeft',
			'HipRight', 'KneeRight', 'AnkleRight', 'FootRight',
		],
		bones: [
			[ 0, 1 ], [ 1, 2 ], [ 2, 3 ], [ 2, 4 ], [ 4, 5 ], [ 5, 6 ], [ 6, 7 ], [ 2, 8 ], [ 8, 9 ], [ 9, 10 ], [ 10, 11 ],
			[ 0, 12 ], [ 12, 13 ], [ 13, 14 ], [ 14, 15 ], [ 0, 16 ], [ 16, 17 ], [ 17, 18 ], [ 18, 19 ],
		],
	},
};

function need( ok, what ) {

	if ( ! ok ) throw new Error( `motion preview: ${ what }` );

}

/**
 * @param {object} a arrays as parseNpz gives them ({shape, data}): joints (F, J, 3); optional
 *   valid (F), points (P, 3) with point_offsets (F + 1), colors (P, 3) uint8, joint_names (J), joint_set
 * @param {object} o `fps`; optional `id` and `name` of the motion, `jointSet` (else a.joint_set, else
 *   kinect_v1 for 20 joints as the stored format's default)
 * @returns {{manifest: object, bytes: Uint8Array}} the package's manifest (block 0 holds frames
 *   0 .. F-1 of motion `id`) and that block's bytes, for `new ViewerPackage(manifest).setBlock(0, bytes)`
 */
export function motionPackage( a, { fps, id = 'motion', name = '', jointSet } ) {

	need( a && a.joints && a.joints.shape && a.joints.shape.length === 3 && a.joints.shape[ 2 ] === 3, `joints must be (frames, joints, 3), got ${ a && a.joints ? JSON.stringify( a.joints.shape ) : 'none' }` );
	const [ F, J ] = a.joints.shape;
	need( F > 0 && J > 0, `no frames or no joints (joints ${ JSON.stringify( a.joints.shape ) })` );
	need( Number.isFinite( fps ) && fps > 0, `fps must be a positive number, got ${ fps }` );
	need( a.joints.data.length === F * J * 3, `joints holds ${ a.joints.data.length } values, its shape ${ JSON.stringify( a.joints.shape ) } says ${ F * J * 3 }` );
	need( ! a.valid || a.valid.data.length === F, `valid has ${ a.valid && a.valid.data.length } entries for ${ F } frames` );
	const cloud = !! ( a.points && a.point_offsets );
	const offsets = new Uint32Array( F + 1 ); // re-based: the block's first point is the cloud's point `base`
	const base = cloud ? Number( a.point_offsets.data[ 0 ] ) : 0;
	if ( cloud ) {

		need( a.point_offsets.data.length === F + 1, `point_offsets has ${ a.point_offsets.data.length } entries for ${ F } frames (needs ${ F + 1 })` );
		need( a.points.shape.length === 2 && a.points.shape[ 1 ] === 3, `points must be (points, 3), got ${ JSON.stringify( a.points.shape ) }` );
		let last = base;
		for ( let f = 0; f <= F; f ++ ) {

			const o = Number( a.point_offsets.data[ f ] );
			need( o >= last, `point_offsets decrease at frame ${ f - 1 } (${ last } then ${ o })` );
			offsets[ f ] = o - base;
			last = o;

		}

		need( base >= 0 && last <= a.points.shape[ 0 ], `point_offsets reach point ${ last }, the cloud has ${ a.points.shape[ 0 ] }` );
		need( ! a.colors || a.colors.data.length === a.points.data.length, `colors has ${ a.colors && a.colors.data.length } values for ${ a.points.shape[ 0 ] } points (needs 3 a point)` );

	}

	const P = cloud ? offsets[ F ] : 0;
	const colors = cloud && a.colors ? a.colors.data : null;
	const set = jointSet || ( a.joint_set ? String( a.joint_set.data[ 0 ] ) : J === 20 ? 'kinect_v1' : '' );
	const known = JOINT_SETS[ set ] && JOINT_SETS[ set ].names.length === J ? JOINT_SETS[ set ] : null;
	const names = a.joint_names && a.joint_names.data.length === J ? Array.from( a.joint_names.data, String )
		: known ? known.names : Array.from( { length: J }, ( _, j ) => `joint ${ j }` );

	// the block: boxes, offsets, joints, positions (raw uint16), colors (rgb8)
	const sizes = [ [ 'boxes', F * 6 * 4 ], [ 'offsets', ( F + 1 ) * 4 ], [ 'joints', F * J * 3 * 4 ], [ 'positions', P * 3 * 2 ] ];
	if ( colors ) sizes.push( [ 'colors', P * 3 ] );
	const sections = {};
	let at = 0;
	for ( const [ key, n ] of sizes ) {

		sections[ key ] = [ at, n ];
		at += Math.ceil( n / ALIGN ) * ALIGN;

	}

	const bytes = new Uint8Array( at );
	const view = ( Type, key ) => new Type( bytes.buffer, sections[ key ][ 0 ], sections[ key ][ 1 ] / Type.BYTES_PER_ELEMENT );
	const boxes = view( Float32Array, 'boxes' );
	view( Uint32Array, 'offsets' ).set( offsets );
	const joints = view( Float32Array, 'joints' );
	joints.set( a.joints.data );
	// a frame the sensor did not track: all-zero joints (CloudView holds the last frame over such a frame when it has no points either)
	if ( a.valid ) for ( let f = 0; f < F; f ++ ) if ( ! a.valid.data[ f ] ) joints.fill( 0, f * J * 3, ( f + 1 ) * J * 3 );
	if ( cloud ) quantise( a.points.data, base, offsets, F, boxes, view( Uint16Array, 'positions' ) );
	if ( colors ) view( Uint8Array, 'colors' ).set( colors.subarray( 3 * base, 3 * ( base + P ) ) );

	const manifest = {
		format: 'kinegraph.viewer/2',
		fps,
		start: { motion: id, frame: 0 },
		joint_names: names,
		bones: known ? known.bones : [],
		quantisation: { scheme: 'per-frame bounding box', position_bits: BITS, decode: 'x = box_min + q / (2**bits - 1) * box_extent', coding: 'raw', colors: 'rgb8' },
		motions: [ { id, name, frames: F, loop: null, range: [ 0, F - 1 ], shown: [ [ 0, F - 1 ] ], has_cloud: P > 0, has_colors: !! colors } ],
		transitions: [],
		splices: [],
		blocks: [ { file: 'b000.bin', bytes: bytes.byteLength, holds: { kind: 'motion', motion: id, first: 0, count: F, role: 'preview' }, frames: F, points: P, sections } ],
		total_bytes: bytes.byteLength,
	};
	return { manifest, bytes };

}

// each frame's points in their own box: q = round((x - box_min) / box_extent * 65535) (viewer-package.md)
function quantise( points, base, offsets, F, boxes, out ) {

	for ( let f = 0; f < F; f ++ ) {

		const s = 3 * ( base + offsets[ f ] );
		const e = 3 * ( base + offsets[ f + 1 ] );
		if ( e === s ) continue; // no points: a zero box
		let x0 = Infinity, y0 = Infinity, z0 = Infinity, x1 = - Infinity, y1 = - Infinity, z1 = - Infinity;
		for ( let i = s; i < e; i += 3 ) {

			const x = points[ i ], y = points[ i + 1 ], z = points[ i + 2 ];
			if ( x < x0 ) x0 = x;
			if ( x > x1 ) x1 = x;
			if ( y < y0 ) y0 = y;
			if ( y > y1 ) y1 = y;
			if ( z < z0 ) z0 = z;
			if ( z > z1 ) z1 = z;
			if ( x !== x || y !== y || z !== z ) need( false, `cloud point ${ i / 3 } (frame ${ f }) is not a finite number` );

		}

		need( Number.isFinite( x0 + y0 + z0 + x1 + y1 + z1 ), `frame ${ f } has a cloud point that is not a finite number` );
		const o = f * 6;
		boxes[ o ] = x0;
		boxes[ o + 1 ] = y0;
		boxes[ o + 2 ] = z0;
		boxes[ o + 3 ] = x1 - boxes[ o ];
		boxes[ o + 4 ] = y1 - boxes[ o + 1 ];
		boxes[ o + 5 ] = z1 - boxes[ o + 2 ];
		const lx = boxes[ o ], ly = boxes[ o + 1 ], lz = boxes[ o + 2 ];
		const sx = boxes[ o + 3 ] > 0 ? TOP / boxes[ o + 3 ] : 0;
		const sy = boxes[ o + 4 ] > 0 ? TOP / boxes[ o + 4 ] : 0;
		const sz = boxes[ o + 5 ] > 0 ? TOP / boxes[ o + 5 ] : 0;
		// clamped: the float32 box may round a hair inside the extreme points
		for ( let i = s, k = 3 * offsets[ f ]; i < e; i += 3, k += 3 ) {

			out[ k ] = Math.min( TOP, Math.max( 0, Math.round( ( points[ i ] - lx ) * sx ) ) );
			out[ k + 1 ] = Math.min( TOP, Math.max( 0, Math.round( ( points[ i + 1 ] - ly ) * sy ) ) );
			out[ k + 2 ] = Math.min( TOP, Math.max( 0, Math.round( ( points[ i + 2 ] - lz ) * sz ) ) );

		}

	}

}

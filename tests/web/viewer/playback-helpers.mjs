// Test-side helpers of the viewer tests (kept out of the shipped viewer): switch-latency waits of a
// package at every tap moment, a numpy-like median, and decoding one point of a block to metres.
import { GraphPlayer, playbackModelOf, decodeFrame } from '../../../viewer/src/player.js';

/**
 * Waits of a request for `to` made at every tap moment of `from`'s idle playing (docs "Switch
 * latency": each step of one pass of its loop, or standing at each frame lo..hi without a loop),
 * in the order of `PlaybackModel.taps`; Infinity where `to` cannot be reached. Steps until the
 * target's loop (the request's waitFrames), or with `{ frame: true }` until its first frame
 * (frameWaitFrames). `pkg`: a ViewerPackage (or a GraphPlayer); motions by index or id.
 */
export function requestWaits( pkg, from, to, { frame = false } = {} ) {

	const p = pkg instanceof GraphPlayer ? pkg.pkg : pkg;
	const md = playbackModelOf( p );
	const idx = ( id ) => ( typeof id === 'string' ? p.motionIndex.get( id ) : id );
	const a = idx( from );
	const b = idx( to );
	if ( a === b ) return md.taps( a ).map( () => 0 );
	const w = md.tapWaits( a, b );
	return Array.from( frame ? w.frameWait : w.wait );

}

/** Median of an array of numbers (mean of the middle two for even lengths, like numpy). */
export function median( values ) {

	const v = Array.from( values ).sort( ( x, y ) => x - y );
	const k = v.length >> 1;
	return v.length % 2 ? v[ k ] : ( v[ k - 1 ] + v[ k ] ) / 2;

}

/**
 * Decode point `i` of local frame `local` of resident block `block` of `pkg` into `out` (x, y, z
 * metres), as the viewer's shader dequantises it on the GPU (the frame decoded by codec.js).
 */
export function readPoint( pkg, block, local, i, out ) {

	const b = pkg.blocks[ block ];
	const q = new ( pkg.bits > 8 ? Uint16Array : Uint8Array )( 3 * ( b.offsets[ local + 1 ] - b.offsets[ local ] ) );
	decodeFrame( b, local, q );
	const top = ( 1 << pkg.bits ) - 1;
	const o = local * 6;
	out[ 0 ] = b.boxes[ o ] + q[ 3 * i ] / top * b.boxes[ o + 3 ];
	out[ 1 ] = b.boxes[ o + 1 ] + q[ 3 * i + 1 ] / top * b.boxes[ o + 4 ];
	out[ 2 ] = b.boxes[ o + 2 ] + q[ 3 * i + 2 ] / top * b.boxes[ o + 5 ];
	return out;

}

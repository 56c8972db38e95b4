// kinegraph viewer-package codec: the manifest check and the block decoders (format
// backend/docs/viewer-package.md). Pure functions of bytes: no DOM, no network, so the page, its
// decode worker (decode-worker.js), the editor's previews and Node tests share them.

export const FORMAT = 'kinegraph.viewer/2';
export const FORMAT_1 = 'kinegraph.viewer/1'; // stored packages made before /2: still played (see modelFromManifest)
export const FORMATS = [ FORMAT, FORMAT_1 ];

/** Parse and check a manifest (object or JSON text). */
export function parseManifest( input ) {

	const manifest = typeof input === 'string' ? JSON.parse( input ) : input;
	if ( ! manifest || ! FORMATS.includes( manifest.format ) ) {

		throw new Error( `not a kinegraph viewer package (format ${ manifest && manifest.format }); expected ${ FORMATS.join( ' or ' ) }` );

	}

	for ( const key of [ 'fps', 'motions', 'transitions', 'blocks', 'quantisation' ] ) {

		if ( manifest[ key ] === undefined ) throw new Error( `viewer package manifest lacks "${ key }"` );

	}

	return manifest;

}

// the bytes of a block as a Uint8Array at a 4-aligned offset, checked against the manifest
export function blockBytes( info, data ) {

	const bytes = data instanceof Uint8Array ? data : new Uint8Array( data );
	if ( bytes.byteLength !== info.bytes ) {

		throw new Error( `block ${ info.file } has ${ bytes.byteLength } bytes, the manifest says ${ info.bytes }: download it again` );

	}

	// views need aligned offsets: copy once if the bytes sit at an odd place in their buffer
	return ( bytes.byteOffset % 4 === 0 ) ? bytes : bytes.slice();

}

// (Type, section name) -> typed-array view of that section of the block bytes `buf` (null: absent)
export function sectionView( info, buf ) {

	return ( Type, name ) => {

		const s = info.sections[ name ];
		if ( ! s ) return null;
		return new Type( buf.buffer, buf.byteOffset + s[ 0 ], s[ 1 ] / Type.BYTES_PER_ELEMENT );

	};

}

/**
 * Decode the drawable arrays of block `index` of `manifest` from its bytes.
 *
 * Pure and DOM-free, so the viewer runs it in a Web Worker (src/decode-worker.js) and
 * `ViewerPackage.setBlock` on the calling thread otherwise; both give the same arrays.
 *
 * @returns {{positions: Uint8Array|Uint16Array, colors: Uint8Array|null}} positions (points, 3)
 *   quantised coordinates; colors (points, 3) uint8 or null. Raw positions and unpaletted colours
 *   are views of `data`; decoded ones are new arrays.
 */
export function decodeBlock( manifest, index, data ) {

	const info = manifest.blocks[ index ];
	const buf = blockBytes( info, data );
	const view = sectionView( info, buf );
	let colors = view( Uint8Array, 'colors' );
	if ( info.sections.palette ) {

		colors = info.sections.color_runs
			? expandRuns( view( Uint8Array, 'palette' ), view( Uint8Array, 'color_runs' ), info.points )
			: expandPalette( view( Uint8Array, 'palette' ), view( Uint8Array, 'color_index' ), info.points );

	}
	let positions;
	if ( manifest.quantisation.coding === 'morton-varint' ) {

		positions = decodeMortonVarint( view( Uint8Array, 'positions' ), view( Uint32Array, 'streams' ), view( Uint32Array, 'offsets' ), info.frames, info.points );

	} else {

		positions = view( manifest.quantisation.position_bits === 8 ? Uint8Array : Uint16Array, 'positions' );

	}

	return { positions, colors };

}

/**
 * Expand palette colours (K, 3) and colour runs (per run: the index byte, then the run's length
 * as a LEB128 varint) into (points, 3) uint8, once per block.
 */
export function expandRuns( palette, runs, points ) {

	const out = new Uint8Array( points * 3 );
	let f = 0;
	let i = 0;
	while ( i < runs.length ) {

		const k = runs[ i ++ ] * 3;
		let n = 0;
		let shift = 0;
		let b;
		do {

			if ( i >= runs.length ) throw new Error( 'viewer package block is damaged (colour runs end early): download it again' );
			b = runs[ i ++ ];
			n |= ( b & 0x7f ) << shift;
			shift += 7;

		} while ( b & 0x80 );

		if ( f + n > points ) throw new Error( 'viewer package block is damaged (too many coloured points): download it again' );
		const r = palette[ k ], g = palette[ k + 1 ], bl = palette[ k + 2 ];
		for ( let e = f + n; f < e; f ++ ) {

			out[ 3 * f ] = r;
			out[ 3 * f + 1 ] = g;
			out[ 3 * f + 2 ] = bl;

		}

	}

	if ( f !== points ) throw new Error( 'viewer package block is damaged (colour runs hold too few points): download it again' );
	return out;

}

/** Expand palette colours (K, 3) and one index byte a point into (points, 3) uint8, once per block. */
export function expandPalette( palette, index, points ) {

	const out = new Uint8Array( points * 3 );
	for ( let i = 0; i < points; i ++ ) {

		const k = index[ i ] * 3;
		out[ 3 * i ] = palette[ k ];
		out[ 3 * i + 1 ] = palette[ k + 1 ];
		out[ 3 * i + 2 ] = palette[ k + 2 ];

	}

	return out;

}

function compact3( x ) {

	x &= 0x09249249;
	x = ( x | ( x >>> 2 ) ) & 0x030C30C3;
	x = ( x | ( x >>> 4 ) ) & 0x0300F00F;
	x = ( x | ( x >>> 8 ) ) & 0x000000FF;
	return x;

}

/**
 * Decode a block's Morton-varint positions (once, when the block arrives) into (points, 3) uint8.
 * Each frame's stream is LEB128 gaps between the sorted Morton codes of its points.
 */
export function decodeMortonVarint( bytes, streams, offsets, frames, points ) {

	const out = new Uint8Array( points * 3 );
	for ( let f = 0; f < frames; f ++ ) {

		let p = streams[ f ];
		const end = streams[ f + 1 ];
		let code = 0;
		for ( let i = offsets[ f ], n = offsets[ f + 1 ]; i < n; i ++ ) {

			let gap = 0;
			let shift = 0;
			let b;
			do {

				if ( p >= end ) throw new Error( 'viewer package block is damaged (varint stream ends early): download it again' );
				b = bytes[ p ++ ];
				gap |= ( b & 0x7f ) << shift;
				shift += 7;

			} while ( b & 0x80 );

			code += gap;
			out[ 3 * i ] = compact3( code );
			out[ 3 * i + 1 ] = compact3( code >>> 1 );
			out[ 3 * i + 2 ] = compact3( code >>> 2 );

		}

	}

	return out;

}

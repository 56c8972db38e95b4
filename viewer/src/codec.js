// kinegraph viewer-package codec: the manifest check, a block's sections as views of its bytes,
// and the decoding of one frame (format backend/docs/viewer-package.md). Pure functions of bytes:
// no DOM, no network, so the page, the editor's previews and Node tests share them.
//
// A block stays in memory as it was downloaded (Morton-varint positions, palette colours: about
// 2.2 bytes a point); a frame is decoded only when it is shown, straight into the view's
// streaming buffers (decodeFrame). Decoding whole blocks on arrival made them 3 + 3 bytes a point
// (1,066 MB for session-20's 180 MB package), so a 300 MB budget held a fraction of a package and
// blocks were evicted and fetched again (backend/docs/method.md, "Sessions at scale").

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
 * What a block keeps in memory: typed-array views of its downloaded bytes (`bytes`), nothing
 * decoded. `encodedPositions` is the Morton-varint byte stream (with `streams`, each frame's byte
 * range) or, with raw coding, the quantised coordinates (points, 3) uint8/uint16; colours are
 * `rgb` (points, 3), or `palette` with `colorIndex` (one byte a point) or `colorRuns`; for runs,
 * `runStart`/`runSkip` say where each frame's colours begin (one pass over the runs, here).
 * Checks the block's size; damaged runs are refused with a message.
 */
export function blockViews( manifest, index, data ) {

	const info = manifest.blocks[ index ];
	const buf = blockBytes( info, data );
	const view = sectionView( info, buf );
	const morton = manifest.quantisation.coding === 'morton-varint';
	const b = {
		bytes: buf,
		frames: info.frames,
		points: info.points,
		boxes: view( Float32Array, 'boxes' ), // (frames, 2, 3): min xyz, extent xyz
		offsets: view( Uint32Array, 'offsets' ), // (frames + 1): first point of each frame
		joints: view( Float32Array, 'joints' ), // (frames, J, 3) metres
		streams: morton ? view( Uint32Array, 'streams' ) : null,
		encodedPositions: morton ? view( Uint8Array, 'positions' ) : view( manifest.quantisation.position_bits === 8 ? Uint8Array : Uint16Array, 'positions' ),
		rgb: view( Uint8Array, 'colors' ),
		palette: view( Uint8Array, 'palette' ),
		colorIndex: view( Uint8Array, 'color_index' ),
		colorRuns: view( Uint8Array, 'color_runs' ),
		runStart: null,
		runSkip: null,
		hasColors: false,
	};
	b.hasColors = !! ( b.rgb || b.palette );
	if ( b.palette && b.colorRuns ) {

		const at = colorRunIndex( b.colorRuns, b.offsets, info.frames, info.points );
		b.runStart = at.start;
		b.runSkip = at.skip;

	}

	return b;

}

/** Bytes `blockViews` keeps beside the block's own: the per-frame colour-run index. */
export function indexBytes( info ) {

	return info.sections.color_runs ? 8 * ( info.frames + 1 ) : 0;

}

/**
 * Decode local frame `f` of a block (`blockViews`) into `positions` ((n, 3) quantised
 * coordinates, from index 0) and, when the block has colours and `colors` is given, `colors`
 * ((n, 3) uint8). Returns n, the frame's point count. Allocates nothing.
 */
export function decodeFrame( block, f, positions, colors = null ) {

	const s = block.offsets[ f ];
	const n = block.offsets[ f + 1 ] - s;
	if ( block.streams ) decodeMortonFrame( block.encodedPositions, block.streams[ f ], block.streams[ f + 1 ], n, positions );
	else positions.set( block.encodedPositions.subarray( 3 * s, 3 * ( s + n ) ) );
	if ( colors && block.hasColors ) {

		if ( block.rgb ) colors.set( block.rgb.subarray( 3 * s, 3 * ( s + n ) ) );
		else if ( block.runStart ) expandRunsFrame( block.palette, block.colorRuns, block.runStart[ f ], block.runSkip[ f ], n, colors );
		else expandPaletteRange( block.palette, block.colorIndex, s, n, colors );

	}

	return n;

}

// one LEB128 varint of `bytes` at `at.p` (advanced), or -1 when the bytes end first
function varint( bytes, at, end ) {

	let v = 0;
	let shift = 0;
	let b;
	do {

		if ( at.p >= end ) return - 1;
		b = bytes[ at.p ++ ];
		v += ( b & 0x7f ) * 2 ** shift;
		shift += 7;

	} while ( b & 0x80 );

	return v;

}

/**
 * Where each frame's colours begin in colour runs (per run: the palette index byte, then the
 * run's length as a LEB128 varint): for frame f, the byte of the run holding its first point
 * (`start[f]`) and how many of that run's points belong to earlier frames (`skip[f]`).
 */
export function colorRunIndex( runs, offsets, frames, points ) {

	const start = new Uint32Array( frames + 1 );
	const skip = new Uint32Array( frames + 1 );
	const at = { p: 0 };
	let first = 0; // the run's first point
	let f = 0;
	while ( at.p < runs.length ) {

		const byte = at.p ++;
		const n = varint( runs, at, runs.length );
		if ( n < 0 ) throw new Error( 'viewer package block is damaged (colour runs end early): download it again' );
		for ( ; f <= frames && offsets[ f ] < first + n; f ++ ) {

			start[ f ] = byte;
			skip[ f ] = offsets[ f ] - first;

		}

		first += n;
		if ( first > points ) throw new Error( 'viewer package block is damaged (too many coloured points): download it again' );

	}

	if ( first !== points ) throw new Error( 'viewer package block is damaged (colour runs hold too few points): download it again' );
	for ( ; f <= frames; f ++ ) start[ f ] = runs.length; // frames after the last point (none of their own)
	return { start, skip };

}

/** Expand `n` points of colour runs from the run at byte `p`, `skip` of its points already used, into `out` (n, 3). */
export function expandRunsFrame( palette, runs, p, skip, n, out ) {

	const at = { p };
	let i = 0;
	while ( i < n ) {

		if ( at.p >= runs.length ) throw new Error( 'viewer package block is damaged (colour runs end early): download it again' );
		const k = runs[ at.p ++ ] * 3;
		const len = varint( runs, at, runs.length );
		if ( len < 0 ) throw new Error( 'viewer package block is damaged (colour runs end early): download it again' );
		const r = palette[ k ], g = palette[ k + 1 ], bl = palette[ k + 2 ];
		for ( let e = Math.min( n, i + len - skip ); i < e; i ++ ) {

			out[ 3 * i ] = r;
			out[ 3 * i + 1 ] = g;
			out[ 3 * i + 2 ] = bl;

		}

		skip = 0;

	}

	return out;

}

/** Expand palette colours (K, 3) of points s .. s + n - 1 (one index byte a point) into `out` (n, 3). */
export function expandPaletteRange( palette, index, s, n, out ) {

	for ( let i = 0; i < n; i ++ ) {

		const k = index[ s + i ] * 3;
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
 * Decode one frame's Morton-varint stream (bytes p .. end - 1: LEB128 gaps between the sorted
 * Morton codes of its n points) into `out` (n, 3) uint8 coordinates.
 */
export function decodeMortonFrame( bytes, p, end, n, out ) {

	let code = 0;
	for ( let i = 0; i < n; i ++ ) {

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

	return out;

}

// kinegraph player: the viewer-package decoder, the playback model and the motion-graph player.
//
// One module shared by the tablet viewer and the editor's previews; it touches no DOM, no
// WebGL and no network except through the `fetch` function handed to `loadPackage`, so Node
// tests import it directly. Format: backend/docs/viewer-package.md; playback rules:
// backend/docs/graph-json.md "Playback (format /2)".
//
// Nothing here allocates per frame: frame lookups fill preallocated reference objects and
// read typed-array views made once per block.

export const FORMAT = 'kinegraph.viewer/2';
const FORMAT_1 = 'kinegraph.viewer/1'; // stored packages made before /2: still played (see modelFromManifest)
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

/**
 * A decoded package: the manifest plus typed-array views of the blocks that have arrived.
 *
 * Frame lookup tables are built once from the manifest; `setBlock` makes the views of one block.
 */
export class ViewerPackage {

	constructor( manifest ) {

		this.manifest = parseManifest( manifest );
		const m = this.manifest;
		this.fps = m.fps;
		this.bits = m.quantisation.position_bits;
		this.jointCount = m.joint_names.length;
		this.motionIndex = new Map( m.motions.map( ( mo, i ) => [ mo.id, i ] ) );
		this.blocks = m.blocks.map( () => null );
		this.loadedCount = 0;
		this.maxPointsPerFrame = 0;
		// memory the resident blocks hold (their bytes and any arrays decoded from them), and
		// which blocks have arrived at least once (a streamed package evicts and fetches again)
		this.blockMemory = new Float64Array( m.blocks.length );
		this.lastMemory = new Float64Array( m.blocks.length ); // what each block took when last here
		this.residentBytes = 0;
		this.seen = new Uint8Array( m.blocks.length );
		this.seenCount = 0;
		this._wakers = [];
		this.closed = false;

		// per motion: block index and local frame index of every stored frame (-1: not in the package)
		this.frameBlock = m.motions.map( ( mo ) => new Int32Array( mo.frames ).fill( - 1 ) );
		this.frameLocal = m.motions.map( ( mo ) => new Int32Array( mo.frames ).fill( - 1 ) );
		this.spliceBlock = new Int32Array( ( m.splices || [] ).length ).fill( - 1 );
		m.blocks.forEach( ( b, bi ) => {

			const h = b.holds;
			if ( h.kind === 'motion' ) {

				const mi = this.motionIndex.get( h.motion );
				for ( let k = 0; k < h.count; k ++ ) {

					this.frameBlock[ mi ][ h.first + k ] = bi;
					this.frameLocal[ mi ][ h.first + k ] = k;

				}

			} else if ( h.kind === 'splice' ) {

				this.spliceBlock[ h.splice ] = bi;

			}

		} );

	}

	/**
	 * Make the views of block `index` from its bytes (ArrayBuffer or Uint8Array).
	 *
	 * `decoded` ({ positions, colors } from `decodeBlock` of the same bytes, e.g. made in a Web
	 * Worker) skips decoding here; without it the block is decoded on this thread.
	 */
	setBlock( index, data, decoded = null ) {

		const info = this.manifest.blocks[ index ];
		const buf = blockBytes( info, data );
		const view = sectionView( info, buf );
		const block = {
			index,
			info,
			frames: info.frames,
			points: info.points,
			bytes: buf,
			boxes: view( Float32Array, 'boxes' ), // (frames, 2, 3): min xyz, extent xyz
			offsets: view( Uint32Array, 'offsets' ), // (frames + 1): first point of each frame
			joints: view( Float32Array, 'joints' ), // (frames, J, 3) metres
			positions: null, // (points, 3) Uint8Array or Uint16Array of quantised coordinates
			colors: view( Uint8Array, 'colors' ), // (points, 3) or null
		};
		const d = decoded || decodeBlock( this.manifest, index, buf );
		block.positions = d.positions;
		block.colors = d.colors;

		for ( let f = 0; f < block.frames; f ++ ) {

			const n = block.offsets[ f + 1 ] - block.offsets[ f ];
			if ( n > this.maxPointsPerFrame ) this.maxPointsPerFrame = n;

		}

		if ( this.blocks[ index ] !== null ) this.dropBlock( index );
		this.loadedCount ++;
		this.blocks[ index ] = block;
		let held = buf.byteLength;
		if ( block.positions && block.positions.buffer !== buf.buffer ) held += block.positions.byteLength;
		if ( block.colors && block.colors.buffer !== buf.buffer ) held += block.colors.byteLength;
		this.blockMemory[ index ] = held;
		this.lastMemory[ index ] = held;
		this.residentBytes += held;
		if ( ! this.seen[ index ] ) {

			this.seen[ index ] = 1;
			this.seenCount ++;

		}

		return block;

	}

	/** Forget block `index` (a streamed package evicts blocks far from the figure; fetched again when needed). */
	dropBlock( index ) {

		if ( this.blocks[ index ] === null ) return;
		this.blocks[ index ] = null;
		this.loadedCount --;
		this.residentBytes -= this.blockMemory[ index ];
		this.blockMemory[ index ] = 0;

	}

	/** Wake a streaming loader waiting for the figure to need something else (`loadPackage` with `order`). */
	wake() {

		const w = this._wakers;
		this._wakers = [];
		for ( const f of w ) f();

	}

	/** Stop a streaming loader (its workers end once their fetches are done). */
	close() {

		this.closed = true;
		this.wake();

	}

	_sleep() {

		return new Promise( ( resolve ) => this._wakers.push( resolve ) );

	}

	/** Block indices of motion `mi` in frame order (cached). */
	motionBlocks( mi ) {

		if ( ! this._motionBlocks ) {

			this._motionBlocks = this.manifest.motions.map( () => [] );
			this.manifest.blocks.forEach( ( b, bi ) => {

				if ( b.holds.kind === 'motion' ) this._motionBlocks[ this.motionIndex.get( b.holds.motion ) ].push( bi );

			} );
			for ( const list of this._motionBlocks ) list.sort( ( a, b ) => this.manifest.blocks[ a ].holds.first - this.manifest.blocks[ b ].holds.first );

		}

		return this._motionBlocks[ mi ];

	}

	hasBlock( index ) {

		return index >= 0 && this.blocks[ index ] !== null;

	}

	/** True when every block of motion `mi` (loop and landing frames) has arrived. */
	motionReady( mi ) {

		const id = this.manifest.motions[ mi ].id;
		return this.manifest.blocks.every( ( b, bi ) => b.holds.kind !== 'motion' || b.holds.motion !== id || this.blocks[ bi ] !== null );

	}

	/** True when splice `si` can be shown: its block and, without its own clouds, the frames it replaces. */
	spliceReady( si ) {

		const sp = this.manifest.splices[ si ];
		if ( ! this.hasBlock( this.spliceBlock[ si ] ) ) return false;
		if ( sp.has_cloud ) return true;
		return sp.replaced.every( ( [ id, f ] ) => this.hasBlock( this.frameBlock[ this.motionIndex.get( id ) ][ f ] ) );

	}

	/** True when transition `ti` can be played: its splice and its target's frames are here. */
	transitionReady( ti ) {

		const t = this.manifest.transitions[ ti ];
		return ( t.splice === null || t.splice === undefined || this.spliceReady( t.splice ) ) && this.motionReady( this.motionIndex.get( t.to ) );

	}

	/**
	 * Decode point `i` of local frame `local` of block `block` into `out` (x, y, z metres).
	 * For tests and picking; rendering dequantises on the GPU from the same numbers.
	 */
	readPoint( block, local, i, out ) {

		const b = this.blocks[ block ];
		const top = ( 1 << this.bits ) - 1;
		const p = ( b.offsets[ local ] + i ) * 3;
		const o = local * 6;
		out[ 0 ] = b.boxes[ o ] + b.positions[ p ] / top * b.boxes[ o + 3 ];
		out[ 1 ] = b.boxes[ o + 1 ] + b.positions[ p + 1 ] / top * b.boxes[ o + 4 ];
		out[ 2 ] = b.boxes[ o + 2 ] + b.positions[ p + 2 ] / top * b.boxes[ o + 5 ];
		return out;

	}

}

// the bytes of a block as a Uint8Array at a 4-aligned offset, checked against the manifest
function blockBytes( info, data ) {

	const bytes = data instanceof Uint8Array ? data : new Uint8Array( data );
	if ( bytes.byteLength !== info.bytes ) {

		throw new Error( `block ${ info.file } has ${ bytes.byteLength } bytes, the manifest says ${ info.bytes }: download it again` );

	}

	// views need aligned offsets: copy once if the bytes sit at an odd place in their buffer
	return ( bytes.byteOffset % 4 === 0 ) ? bytes : bytes.slice();

}

// (Type, section name) -> typed-array view of that section of the block bytes `buf` (null: absent)
function sectionView( info, buf ) {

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

/**
 * Fetch a package progressively: the manifest, then the blocks in manifest order (the first
 * motion's loop first), calling `onBlock(index, pkg)` as each arrives.
 *
 * @param {string} baseUrl URL of the folder holding manifest.json (ends with '/'), or of the manifest itself.
 * @param {object} [options] { fetch, onManifest(pkg), onBlock(index, pkg), concurrency (2), manifestUrl,
 *   waitRetry(err) -> Promise: called when a block's fetch fails without an HTTP answer (network
 *   lost); the block is fetched again once it resolves. Without it the error is thrown.
 *   decode(index, ArrayBuffer, pkg) -> Promise<{ buffer, positions, colors }>: decodes a block off
 *   this thread (`decodeBlock` in a Web Worker), handing back the bytes as `buffer`; without it
 *   blocks are decoded here as they arrive. }
 * @returns {Promise<ViewerPackage>} resolves when every block has arrived.
 */
export async function loadPackage( baseUrl, options = {} ) {

	const fetchFn = options.fetch || globalThis.fetch.bind( globalThis );
	const manifestUrl = options.manifestUrl || ( baseUrl.endsWith( '.json' ) ? baseUrl : baseUrl + 'manifest.json' );
	const base = manifestUrl.slice( 0, manifestUrl.lastIndexOf( '/' ) + 1 );
	const res = await fetchFn( manifestUrl );
	if ( ! res.ok ) throw httpError( res, manifestUrl );
	const pkg = new ViewerPackage( await res.json() );
	if ( options.onManifest ) options.onManifest( pkg );
	let next = 0;
	const worker = async () => {

		while ( next < pkg.manifest.blocks.length ) {

			const i = next ++;
			const data = await fetchBlock( pkg, base, fetchFn, options, i );
			if ( data.decoded ) pkg.setBlock( i, data.decoded.buffer, data.decoded );
			else pkg.setBlock( i, data.bytes );
			if ( options.onBlock ) options.onBlock( i, pkg );

		}

	};

	const n = Math.max( 1, options.concurrency || 2 );
	if ( options.order ) return streamBlocks( pkg, base, fetchFn, options, n );
	await Promise.all( Array.from( { length: n }, worker ) );
	return pkg;

}

/**
 * Blocks by need (issue 16): `options.order(pkg) -> { order, keep }` lists every block, most
 * needed first (`blockOrder`), the first `keep` of which are never evicted; each free fetcher
 * takes the first block of the order that is neither here nor on its way, when the blocks before
 * it and it fit in `options.budgetBytes` (else it waits for `pkg.wake()`). An arrived block that
 * takes the package over budget evicts resident blocks from the end of the order
 * (`options.onEvict(index, pkg)` after each). Resolves once every block has arrived at least
 * once, or, with a budget, once the blocks the order wants first are in and the budget is full;
 * the fetchers go on until `pkg.close()`. A failed fetch (HTTP error, or a network error without
 * `waitRetry`) rejects it, or, once it has resolved, is handed to `options.onError(err)`.
 */
function streamBlocks( pkg, base, fetchFn, options, n ) {

	const budget = options.budgetBytes > 0 ? options.budgetBytes : Infinity;
	const blocks = pkg.manifest.blocks;
	const flying = new Uint8Array( blocks.length );
	let flyingBytes = 0;

	// a block seen before takes the memory it took then; a new one at most its bytes plus its
	// decoded positions and colours
	const estimate = ( i ) => pkg.lastMemory[ i ] || blocks[ i ].bytes + blocks[ i ].points * 3 * ( pkg.bits > 8 ? 3 : 2 );
	const pick = () => {

		const { order, keep } = options.order( pkg );
		// what cannot make room: blocks on their way and the kept ones, then those before the candidate
		let used = flyingBytes;
		for ( let k = 0; k < keep; k ++ ) used += pkg.blockMemory[ order[ k ] ];
		for ( let k = 0; k < order.length; k ++ ) {

			const i = order[ k ];
			if ( pkg.blocks[ i ] !== null || flying[ i ] ) {

				if ( k >= keep ) used += pkg.blockMemory[ i ];
				continue;

			}

			const need = estimate( i );
			return used + need <= budget || used === 0 ? i : - 1;

		}

		return - 1;

	};

	// evict from the end of the order until `room` more bytes fit, only blocks needed later than
	// `spare` (the block that has just arrived or is about to be fetched) and not kept
	const evict = ( spare, room = 0 ) => {

		if ( pkg.residentBytes + flyingBytes + room <= budget ) return;
		const { order, keep } = options.order( pkg );
		const stop = Math.max( keep, order.indexOf( spare ) + 1 );
		for ( let k = order.length - 1; k >= stop && pkg.residentBytes + flyingBytes + room > budget; k -- ) {

			const i = order[ k ];
			if ( pkg.blocks[ i ] === null ) continue;
			pkg.dropBlock( i );
			if ( options.onEvict ) options.onEvict( i, pkg );

		}

	};

	let settled = false;
	let resolveP;
	let rejectP;
	const all = new Promise( ( resolve, reject ) => {

		resolveP = resolve;
		rejectP = reject;

	} );
	const resolveAll = ( value ) => {

		if ( ! settled ) {

			settled = true;
			resolveP( value );

		}

	};
	const fetcher = async () => {

		while ( ! pkg.closed ) {

			const i = pick();
			if ( i < 0 ) {

				// idle: all seen, or the budget full of needed blocks (and none on its way)
				if ( pkg.seenCount === blocks.length || ( budget < Infinity && ! flying.includes( 1 ) ) ) resolveAll( pkg );
				await pkg._sleep();
				continue;

			}

			evict( i, estimate( i ) ); // make room: far blocks go first
			flying[ i ] = 1;
			flyingBytes += estimate( i );
			try {

				const data = await fetchBlock( pkg, base, fetchFn, options, i );
				flying[ i ] = 0;
				flyingBytes -= estimate( i );
				if ( data.decoded ) pkg.setBlock( i, data.decoded.buffer, data.decoded );
				else pkg.setBlock( i, data.bytes );
				evict( i );

			} catch ( err ) {

				flying[ i ] = 0;
				flyingBytes -= estimate( i );
				if ( pkg.closed ) return; // stopped meanwhile: nothing to report
				pkg.close();
				if ( ! settled ) {

					settled = true;
					rejectP( err );

				} else if ( options.onError ) options.onError( err );

				return;

			}

			if ( options.onBlock && pkg.blocks[ i ] !== null ) options.onBlock( i, pkg );
			if ( pkg.seenCount === blocks.length ) resolveAll( pkg );
			pkg.wake(); // the other fetchers: the budget or the order may have changed

		}

	};

	for ( let k = 0; k < n; k ++ ) fetcher();
	return all;

}

// Block i fetched (again and again while `options.waitRetry` allows after a network loss) and, with
// `options.decode`, decoded off this thread: { decoded } or { bytes }. Both loaders use it.
async function fetchBlock( pkg, base, fetchFn, options, i ) {

	const url = base + pkg.manifest.blocks[ i ].file;
	for ( ;; ) {

		let data;
		try {

			const r = await fetchFn( url );
			if ( ! r.ok ) throw httpError( r, url );
			data = await r.arrayBuffer();

		} catch ( err ) {

			if ( err.status || ! options.waitRetry ) throw err;
			await options.waitRetry( err );
			continue;

		}

		if ( options.decode ) return { decoded: await options.decode( i, data, pkg ) };
		return { bytes: data };

	}

}

/**
 * The package's blocks by how soon `player` may show them (issue 16): the transition being
 * played (its splice, the frames it replaces without its own clouds, its target's blocks), the
 * current motion's blocks from the one shown onwards, the quickest route to a motion asked for
 * (the planned route first) — these `keep` blocks are never evicted — then, motion by motion in
 * the order a tap would reach them soonest, the blocks along each one's quickest route, then the
 * rest. Reads the player's state; changes nothing.
 *
 * @returns {{ order: number[], keep: number }}
 */
export function blockOrder( player ) {

	const pkg = player.pkg;
	const m = pkg.manifest;
	const md = player.model;
	const B = m.blocks.length;
	const T = md.transitionCount;
	const seen = new Uint8Array( B );
	const order = [];
	const push = ( bi ) => {

		if ( bi >= 0 && ! seen[ bi ] ) {

			seen[ bi ] = 1;
			order.push( bi );

		}

	};

	const pushMotion = ( mi, from = 0 ) => {

		const list = pkg.motionBlocks( mi );
		let start = 0;
		while ( start < list.length && m.blocks[ list[ start ] ].holds.first + m.blocks[ list[ start ] ].holds.count <= from ) start ++;
		for ( let k = 0; k < list.length; k ++ ) push( list[ ( start + k ) % list.length ] );

	};

	const pushTransition = ( ti ) => {

		const t = m.transitions[ ti ];
		if ( t.splice !== null && t.splice !== undefined ) {

			push( pkg.spliceBlock[ t.splice ] );
			const sp = m.splices[ t.splice ];
			if ( ! sp.has_cloud ) for ( const [ id, f ] of sp.replaced ) push( pkg.frameBlock[ pkg.motionIndex.get( id ) ][ f ] );

		}

		pushMotion( pkg.motionIndex.get( t.to ), t.to_frame );

	};

	const pushLoop = ( mi ) => {

		const lp = m.motions[ mi ].loop;
		if ( lp && lp.splice !== null && lp.splice !== undefined ) push( pkg.spliceBlock[ lp.splice ] );

	};

	const e = player.currentEdge;
	if ( ! player.standing && e >= 0 && e < T ) pushTransition( e );
	const here = player.motion;
	const frame = player.frame >= 0 ? player.frame : player.standFrame;
	pushLoop( here );
	pushMotion( here, frame );
	player._anchor();
	const a = [ player.anchorMotion, player.anchorFrame, player.anchorAhead ];
	if ( player.planned >= 0 && player.planned < T ) pushTransition( player.planned );
	const goal = player.target >= 0 ? player.target : player.home;
	if ( goal >= 0 && goal !== here ) {

		const p = md.plan( goal, a[ 0 ], a[ 1 ], a[ 2 ], null );
		if ( p ) for ( const ti of p.route ) {

			if ( ti < T ) pushTransition( ti );

		}

	}

	const keep = order.length;
	// the routes a tap can start: the motions by how soon a tap would reach them
	const plans = [];
	for ( let b = 0; b < md.motionCount; b ++ ) {

		if ( b === here ) continue;
		const p = md.plan( b, a[ 0 ], a[ 1 ], a[ 2 ], null );
		if ( p ) plans.push( [ p.frameWait, p.route ] );

	}

	plans.sort( ( x, y ) => x[ 0 ] - y[ 0 ] );
	for ( const [ , route ] of plans ) for ( const ti of route ) if ( ti < T ) pushTransition( ti );
	for ( let b = 0; b < md.motionCount; b ++ ) pushLoop( b );
	for ( let bi = 0; bi < B; bi ++ ) push( bi );
	return { order, keep };

}

function httpError( res, url ) {

	const err = new Error( `HTTP ${ res.status } for ${ url }` );
	err.status = res.status;
	return err;

}

// ---------------------------------------------------------------------------------- playback
//
// The /2 playback rules (backend/docs/graph-json.md "Playback (format /2)"), implemented once in
// Python (backend/kinegraph/motion/playback.py: PlaybackModel, Player) and once here, mirroring it
// line by line; tests/golden/playback_cases.json (made from real builds) keeps the two identical.
//
// An edge E (a loop or a transition) goes from frame p of motion a to frame q1 of motion b with
// splice half-width n >= 0. Taking it shows 2n spliced frames in place of a's p-n+1..p and b's
// q1..q1+n-1, then continues with b's captured frame q1+n.
//   entry(E) = p - n + 1        the source frame its first shown frame stands in for
//   land(E)  = q1 + n - 1       (q1 when n = 0) where the player stands when its frames are done
//   span(E)  = max(2n - 1, 0)   steps from its first shown frame until then
// "Standing at (m, f)": the player has just shown m's frame f (or the last frame of an edge that
// lands there). Every step shows one frame; all waits are whole numbers of steps.

const INF = Infinity;

/**
 * Waits, plans and routes of the /2 playback rules for one graph (pure: numbers in, numbers out).
 *
 * Edges are numbered as in Python's model: transitions 0..T-1 in manifest order, then motion m's
 * loop as edge T + m (`loopEdge(m)`); the per-edge arrays below have T + M entries (-1 where a
 * motion has no loop).
 *
 * @param {object} graph
 *   frames: frame count per motion;
 *   loops: per motion null or { start, end, n, matrix } (the loop edge end -> start);
 *   transitions: [{ source, target, fromFrame, toFrame, n, matrix, ignored }] (motion indices;
 *     `ignored`: left out of the graph, e.g. a /1 package does not store its frames);
 *   start: { motion, frame } or null (default: the loop start of the first motion with a loop,
 *     else frame 0 of motion 0).
 *   `matrix` is a floor alignment, 4x4 row-major nested arrays (target into source coordinates),
 *   or null; the model keeps it column-major for the player (`edgeMatrix`).
 */
export class PlaybackModel {

	constructor( { frames, loops, transitions, start = null } ) {

		const M = frames.length;
		const T = transitions.length;
		if ( loops.length !== M ) throw new Error( `${ loops.length } loops for ${ M } motions; give one (or null) per motion` );
		this.motionCount = M;
		this.transitionCount = T;
		this.frames = Int32Array.from( frames );
		const E = T + M;
		this.edgeSource = new Int32Array( E ).fill( - 1 );
		this.edgeTarget = new Int32Array( E ).fill( - 1 );
		this.edgeFrom = new Int32Array( E ).fill( - 1 ); // p: the transition's from_frame, the loop's end
		this.edgeTo = new Int32Array( E ).fill( - 1 ); // q1: the transition's to_frame, the loop's start
		this.edgeHalfWidth = new Int32Array( E ); // n
		this.edgeEntry = new Int32Array( E ).fill( - 1 );
		this.edgeLand = new Int32Array( E ).fill( - 1 );
		this.edgeSpan = new Int32Array( E );
		this.edgeMatrix = new Array( E ).fill( null ); // Float64Array(16) column-major, or null (identity)
		this.hasLoop = new Uint8Array( M );
		this.ignored = new Uint8Array( T );
		const set = ( e, a, p, b, q1, n, matrix ) => {

			if ( ! Number.isInteger( n ) || n < 0 ) throw new Error( `edge ${ e }: splice half-width ${ n } must be a whole number >= 0` );
			this.edgeSource[ e ] = a;
			this.edgeTarget[ e ] = b;
			this.edgeFrom[ e ] = p;
			this.edgeTo[ e ] = q1;
			this.edgeHalfWidth[ e ] = n;
			this.edgeEntry[ e ] = p - n + 1;
			this.edgeLand[ e ] = n > 0 ? q1 + n - 1 : q1;
			this.edgeSpan[ e ] = Math.max( 2 * n - 1, 0 );
			this.edgeMatrix[ e ] = matrix ? columnMajor( matrix ) : null;

		};

		loops.forEach( ( lp, i ) => {

			if ( ! lp ) return;
			if ( ! ( 0 <= lp.start && lp.start < lp.end && lp.end < this.frames[ i ] ) ) throw new Error( `loop of motion ${ i } must go from its end back to its start inside the motion, got ${ lp.start }..${ lp.end } of ${ this.frames[ i ] } frames` );
			set( T + i, i, lp.end, i, lp.start, lp.n, lp.matrix );
			this.hasLoop[ i ] = 1;

		} );
		transitions.forEach( ( t, k ) => {

			if ( ! ( t.source >= 0 && t.source < M && t.target >= 0 && t.target < M ) || t.source === t.target ) throw new Error( `transition ${ k } must join two different motions of the graph, got ${ t.source } -> ${ t.target }` );
			if ( ! ( t.fromFrame >= 0 && t.fromFrame < this.frames[ t.source ] && t.toFrame >= 0 && t.toFrame < this.frames[ t.target ] ) ) throw new Error( `transition ${ k } frames ${ t.fromFrame } -> ${ t.toFrame } lie outside the motions` );
			set( k, t.source, t.fromFrame, t.target, t.toFrame, t.n, t.matrix );
			if ( t.ignored ) this.ignored[ k ] = 1;

		} );

		// transitions out of / into each motion, ascending (ties go to the lowest index)
		const out = Array.from( { length: M }, () => [] );
		const into = Array.from( { length: M }, () => [] );
		for ( let k = 0; k < T; k ++ ) {

			if ( this.ignored[ k ] ) continue;
			out[ this.edgeSource[ k ] ].push( k );
			into[ this.edgeTarget[ k ] ].push( k );

		}

		this.transitionsOut = out.map( ( v ) => Int32Array.from( v ) );
		this.transitionsInto = into.map( ( v ) => Int32Array.from( v ) );

		if ( start ) {

			this.startMotion = start.motion;
			this.startFrame = start.frame;

		} else {

			const looped = this.hasLoop.indexOf( 1 );
			this.startMotion = looped >= 0 ? looped : 0;
			this.startFrame = looped >= 0 ? this.edgeTo[ T + looped ] : 0;

		}

		this._ranges();
		this.bestTotal = INF; // the sum of the last `best` call
		// per target b: least steps from each transition's first shown frame until b is reached,
		// i.e. b's first frame is shown (G_b of the spec), and the next transition of the route
		// after each one (-1: into b)
		this.stepsToReach = [];
		this.nextOnRoute = [];
		this.stepsToLoop = []; // steps until b's loop, along that route
		for ( let b = 0; b < M; b ++ ) this._routes( b );

	}

	/** Edge number of motion m's loop (-1: none). */
	loopEdge( m ) {

		return this.hasLoop[ m ] ? this.transitionCount + m : - 1;

	}

	// lo(m), hi(m): the captured frames a player can ever show (docs "Shown range")
	_ranges() {

		const M = this.motionCount;
		const T = this.transitionCount;
		const lo = new Float64Array( M ).fill( INF );
		const hi = new Float64Array( M ).fill( - INF );
		const low = ( m, f ) => ( lo[ m ] = Math.min( lo[ m ], f ) );
		const high = ( m, f ) => ( hi[ m ] = Math.max( hi[ m ], f ) );
		for ( let m = 0; m < M; m ++ ) {

			if ( ! this.hasLoop[ m ] ) continue;
			low( m, this.edgeTo[ T + m ] );
			high( m, this.edgeFrom[ T + m ] );

		}

		for ( let k = 0; k < T; k ++ ) {

			if ( this.ignored[ k ] ) continue;
			low( this.edgeTarget[ k ], this.edgeTo[ k ] );
			high( this.edgeSource[ k ], this.edgeEntry[ k ] - 1 );
			high( this.edgeTarget[ k ], this.edgeLand[ k ] );

		}

		low( this.startMotion, this.startFrame );
		high( this.startMotion, this.startFrame );
		this.lo = Int32Array.from( lo, ( v ) => ( v === INF ? 0 : v ) );
		this.hi = Int32Array.from( hi, ( v, m ) => ( v === - INF ? this.frames[ m ] - 1 : Math.min( v, this.frames[ m ] - 1 ) ) );

	}

	/** Steps from standing at (m, f) until an edge with entry x in m shows its first frame (Infinity: never). */
	wait( m, f, x ) {

		if ( x >= f + 1 ) return x - f;
		const L = this.transitionCount + m;
		if ( this.hasLoop[ m ] && f + 1 <= this.edgeEntry[ L ] ) {

			// the player takes the loop before it could reach anything else
			return x >= this.edgeLand[ L ] + 1 ? x - f + this.edgeFrom[ L ] - this.edgeTo[ L ] + 1 : INF;

		}

		const cut = this.hasLoop[ m ] ? this.edgeTo[ L ] : this.lo[ m ]; // rule 4: on to hi, then a cut
		return x >= cut + 1 ? Math.max( this.hi[ m ], f ) - f + 1 + x - cut : INF;

	}

	/** Steps from transition k's first shown frame until its target's loop (its first frame without one): it lands and plays into the loop. */
	goal( k ) {

		const b = this.edgeTarget[ k ];
		let g = this.edgeHalfWidth[ k ];
		if ( this.hasLoop[ b ] ) {

			const L = this.transitionCount + b;
			const q1 = this.edgeTo[ k ];
			if ( q1 < this.edgeTo[ L ] ) g += this.edgeTo[ L ] - q1;
			else if ( q1 > this.edgeFrom[ L ] ) g += this.hi[ b ] - q1 + 1;

		}

		return g;

	}

	// Dijkstra backwards from the transitions into b: G_b, the route's next transition (the
	// lowest-index minimiser, as a plan made at the end of the transition chooses) and the steps
	// until b's loop along that route (Python: PlaybackModel._routes)
	_routes( b ) {

		const T = this.transitionCount;
		const g = new Float64Array( T ).fill( INF );
		const next = new Int32Array( T ).fill( - 1 );
		const done = new Uint8Array( T );
		const order = [];
		const heap = new MinHeap();
		for ( const k of this.transitionsInto[ b ] ) {

			g[ k ] = this.edgeHalfWidth[ k ];
			heap.push( g[ k ], k );

		}

		while ( heap.size > 0 ) {

			const d = heap.topKey;
			const i = heap.pop();
			if ( done[ i ] ) continue;
			done[ i ] = 1;
			order.push( i );
			const src = this.edgeSource[ i ];
			const x = this.edgeEntry[ i ];
			for ( const e of this.transitionsInto[ src ] ) {

				if ( this.edgeTarget[ e ] === b || done[ e ] ) continue;
				const v = this.edgeSpan[ e ] + this.wait( src, this.edgeLand[ e ], x ) + d;
				// every wait is at least one step, so all of e's minimisers are popped before e
				if ( v < g[ e ] || ( v === g[ e ] && i < next[ e ] ) ) {

					if ( v < g[ e ] ) heap.push( v, e );
					g[ e ] = v;
					next[ e ] = i;

				}

			}

		}

		const loop = new Float64Array( T ).fill( INF );
		for ( const i of order ) { // a transition's next one was popped before it

			loop[ i ] = this.edgeTarget[ i ] === b ? this.goal( i ) : g[ i ] - g[ next[ i ] ] + loop[ next[ i ] ];

		}

		this.stepsToReach.push( g );
		this.nextOnRoute.push( next );
		this.stepsToLoop.push( loop );

	}

	/** True when every transition of the route to b that starts with u can be played (its blocks are in). */
	routeAvailable( b, u, available ) {

		const next = this.nextOnRoute[ b ];
		for ( let e = u, hops = 0; e >= 0 && hops <= this.transitionCount; e = next[ e ], hops ++ ) {

			if ( ! available( e ) ) return false;
			if ( this.edgeTarget[ e ] === b ) return true;

		}

		return false;

	}

	/**
	 * The transition out of m (lowest index on ties) minimising r + wait + G_b for a request for b
	 * made standing at (m, f) r steps ahead; -1 when none. The sum is left in `bestTotal`.
	 * `available` (transition index -> bool, or null) skips transitions that cannot be played yet.
	 * Allocates nothing (the player calls it while playing).
	 */
	best( b, m, f, r, available = null ) {

		const g = this.stepsToReach[ b ];
		const out = this.transitionsOut[ m ];
		let best = - 1;
		let total = INF;
		for ( let i = 0; i < out.length; i ++ ) {

			const u = out[ i ];
			if ( ! ( g[ u ] < INF ) || ( available !== null && ! this.routeAvailable( b, u, available ) ) ) continue;
			const s = r + this.wait( m, f, this.edgeEntry[ u ] ) + g[ u ];
			if ( s < total ) {

				best = u;
				total = s;

			}

		}

		this.bestTotal = total;
		return best;

	}

	/** Transition indices of the route to b that starts with transition k. */
	route( b, k ) {

		const out = [ k ];
		const next = this.nextOnRoute[ b ];
		while ( this.edgeTarget[ out[ out.length - 1 ] ] !== b ) {

			const nxt = next[ out[ out.length - 1 ] ];
			if ( nxt < 0 || out.length > this.transitionCount ) throw new Error( `route to motion ${ b } broken after transition ${ out[ out.length - 1 ] }` );
			out.push( nxt );

		}

		return out;

	}

	/**
	 * The plan of a request for motion b made standing at (m, f) r steps ahead; null when b
	 * cannot be reached from there, else { transition, wait, firstWait, frameWait, route }: the
	 * first transition, steps until b's loop (its first frame without a loop) along the route,
	 * until that transition's first frame, until b's first frame (what the plan minimises), and
	 * the transition indices of the route.
	 */
	plan( b, m, f, r = 0, available = null ) {

		const u = this.best( b, m, f, r, available );
		if ( u < 0 ) return null;
		const total = this.bestTotal;
		return {
			transition: u,
			wait: total - this.stepsToReach[ b ][ u ] + this.stepsToLoop[ b ][ u ],
			firstWait: r + this.wait( m, f, this.edgeEntry[ u ] ),
			frameWait: total,
			route: this.route( b, u ),
		};

	}

	/** [frame, r] of every tap moment of motion a's idle playing (one pass of its loop, or lo..hi). */
	taps( a ) {

		const out = [];
		if ( ! this.hasLoop[ a ] ) {

			for ( let f = this.lo[ a ]; f <= this.hi[ a ]; f ++ ) out.push( [ f, 0 ] );
			return out;

		}

		const L = this.transitionCount + a;
		const n = this.edgeHalfWidth[ L ];
		for ( let f = this.edgeTo[ L ] + n; f <= this.edgeFrom[ L ] - n; f ++ ) out.push( [ f, 0 ] );
		for ( let k = 0; k < 2 * n; k ++ ) out.push( [ this.edgeLand[ L ], this.edgeSpan[ L ] - k ] );
		return out;

	}

	/**
	 * For every tap moment of a (`taps(a)`): steps until b's loop (`wait`), until b's first frame
	 * (`frameWait`), Infinity where b cannot be reached, and the first transition (`first`, -1).
	 */
	tapWaits( a, b ) {

		const taps = this.taps( a );
		const wait = new Float64Array( taps.length ).fill( INF );
		const frameWait = new Float64Array( taps.length ).fill( INF );
		const first = new Int32Array( taps.length ).fill( - 1 );
		taps.forEach( ( [ f, r ], i ) => {

			const u = this.best( b, a, f, r );
			if ( u < 0 ) return;
			wait[ i ] = this.bestTotal - this.stepsToReach[ b ][ u ] + this.stepsToLoop[ b ][ u ];
			frameWait[ i ] = this.bestTotal;
			first[ i ] = u;

		} );
		return { wait, frameWait, first };

	}

	/** reach[a][b]: some tap moment of a can reach b (the diagonal is true). */
	reach() {

		const M = this.motionCount;
		const R = Array.from( { length: M }, ( _, a ) => Array.from( { length: M }, ( _2, b ) => a === b ) );
		for ( let a = 0; a < M; a ++ ) {

			const taps = this.taps( a );
			for ( let b = 0; b < M && taps.length; b ++ ) {

				if ( a === b ) continue;
				const g = this.stepsToReach[ b ];
				R[ a ][ b ] = Array.prototype.some.call( this.transitionsOut[ a ], ( u ) => g[ u ] < INF && taps.some( ( [ f ] ) => this.wait( a, f, this.edgeEntry[ u ] ) < INF ) );

			}

		}

		return R;

	}

}

// a binary min-heap of (key, value) pairs, ties broken by the smaller value (as Python's heapq of tuples)
class MinHeap {

	constructor() {

		this.keys = [];
		this.values = [];

	}

	get size() {

		return this.keys.length;

	}

	get topKey() {

		return this.keys[ 0 ];

	}

	_less( i, j ) {

		return this.keys[ i ] < this.keys[ j ] || ( this.keys[ i ] === this.keys[ j ] && this.values[ i ] < this.values[ j ] );

	}

	_swap( i, j ) {

		const k = this.keys[ i ];
		const v = this.values[ i ];
		this.keys[ i ] = this.keys[ j ];
		this.values[ i ] = this.values[ j ];
		this.keys[ j ] = k;
		this.values[ j ] = v;

	}

	push( key, value ) {

		let i = this.keys.length;
		this.keys.push( key );
		this.values.push( value );
		while ( i > 0 ) {

			const parent = ( i - 1 ) >> 1;
			if ( ! this._less( i, parent ) ) break;
			this._swap( i, parent );
			i = parent;

		}

	}

	pop() {

		const top = this.values[ 0 ];
		const lastKey = this.keys.pop();
		const lastValue = this.values.pop();
		if ( this.keys.length > 0 ) {

			this.keys[ 0 ] = lastKey;
			this.values[ 0 ] = lastValue;
			let i = 0;
			for ( ;; ) {

				const l = 2 * i + 1;
				const r = l + 1;
				let m = i;
				if ( l < this.keys.length && this._less( l, m ) ) m = l;
				if ( r < this.keys.length && this._less( r, m ) ) m = r;
				if ( m === i ) break;
				this._swap( i, m );
				i = m;

			}

		}

		return top;

	}

}

/**
 * The playback model of a viewer manifest: "kinegraph.viewer/2", a stored "kinegraph.viewer/1"
 * package, or the manifest-like graphs of tests/golden/playback_cases.json.
 *
 * /2: each edge's `n`, the loop's `alignment`, `start`. /1 (read as /2): an edge's n is its
 * splice's (0 without one), start is the loop start of the first motion with a loop, and
 * transitions whose entry (from_frame - n + 1) lies outside their source's loop (its whole
 * motion without one) are ignored: /1 packages store only loop and landing frames, and the /1
 * player never took them either.
 *
 * A motion's `range` [lo, hi], when given, must equal the one the rules give: the encoder
 * stored exactly the frames of its range and computed the announced waits with the same rules,
 * so a different range means a package made with other rules; it is refused (an Error naming the
 * motion) rather than played with frames missing and waits that do not hold.
 */
export function modelFromManifest( manifest ) {

	const legacy = manifest.format === FORMAT_1;
	const motions = manifest.motions;
	const index = new Map( motions.map( ( mo, i ) => [ mo.id, i ] ) );
	const motionOf = ( id, what ) => {

		const i = index.get( id );
		if ( i === undefined ) throw new Error( `${ what } names motion ${ id }, which is not in this package` );
		return i;

	};

	const splices = manifest.splices || [];
	const halfWidth = ( edge ) => {

		if ( ! legacy && edge.n !== undefined && edge.n !== null ) return edge.n;
		const s = edge.splice;
		return s !== null && s !== undefined && splices[ s ] ? splices[ s ].n : 0;

	};

	const matrixOf = ( al ) => ( al && al.matrix ? al.matrix : null );
	const loops = motions.map( ( mo ) => ( mo.loop ? { start: mo.loop.start, end: mo.loop.end, n: halfWidth( mo.loop ), matrix: legacy ? null : matrixOf( mo.loop.alignment ) } : null ) );
	const transitions = manifest.transitions.map( ( t, k ) => {

		const source = motionOf( t.from, `transition ${ k }` );
		const n = halfWidth( t );
		let ignored = false;
		if ( legacy ) {

			const mo = motions[ source ];
			const [ s, e ] = mo.loop ? [ mo.loop.start, mo.loop.end ] : mo.play ? [ mo.play.start, mo.play.end ] : [ 0, mo.frames - 1 ];
			const entry = t.from_frame - n + 1;
			ignored = entry < s || entry > e;

		}

		return { source, target: motionOf( t.to, `transition ${ k }` ), fromFrame: t.from_frame, toFrame: t.to_frame, n, matrix: matrixOf( t.alignment ), ignored };

	} );
	const start = ! legacy && manifest.start ? { motion: motionOf( manifest.start.motion, 'start' ), frame: manifest.start.frame } : null;
	const model = new PlaybackModel( { frames: motions.map( ( mo ) => mo.frames ), loops, transitions, start } );
	motions.forEach( ( mo, i ) => {

		if ( ! mo.range ) return;
		if ( mo.range[ 0 ] !== model.lo[ i ] || mo.range[ 1 ] !== model.hi[ i ] ) {

			throw new Error( `viewer package motion ${ mo.id } has range [${ mo.range }] but the playback rules give [${ model.lo[ i ] }, ${ model.hi[ i ] }]: it was made with other rules; publish it again` );

		}

	} );
	return model;

}

/**
 * The motion-graph player (the /2 rules; the tablet viewer and the editor's previews).
 *
 * Each `step()` shows one frame. Standing at (m, f) the next step (1) takes the planned
 * transition when its entry is f + 1, else (2) takes m's loop when its entry is f + 1 (unless
 * the plan leaves m later: the player then plays on past the loop), else (3) shows captured
 * f + 1 up to hi(m), else (4) cuts back to the loop start (lo(m) without a loop). An edge shows
 * its 2n spliced frames; from the n-th on the figure is in the target's coordinates and
 * `world ← world · alignment` (loops with an alignment too). `request(b)` plans the quickest
 * route to b (reaching b = showing the first frame of its loop); the player plans again at the
 * end of each transition and fulfils the request at the end of a transition into b. Without a
 * target, a motion without a loop heads home (the looped motion it stood in last, else the one
 * reached soonest).
 *
 * Options: `isAvailable(transition) -> bool` (a transition whose blocks are still loading is
 * skipped when planning; `replan()` when more has arrived, and a pending request without a plan
 * is planned again on later steps), `onEvent({ type, transition, motion, frameCount })`:
 * 'switch-start' when a transition's first frame is shown, 'arrive' when a visitor's request
 * is fulfilled (at the end of the transition into the target).
 *
 * After `step()` or `reset()` read `motion` (the motion of the captured frame shown, or the
 * edge's target inside an edge), `frame` (captured frame, -1 when a spliced frame is shown),
 * `edge` (transition index, -(m + 2) for motion m's loop, -1 none), `spliceFrame` (k, the
 * edge's spliced frame), `splice` (its splice index, -1 when a captured frame is shown), `world`
 * (Float64Array(16), column-major), and the render references `cloudRef` / `jointRef`
 * ({ block, local }). `step()` allocates nothing (but the event objects handed to `onEvent`):
 * the routes are precomputed per target, and plans (on requests, at the end of transitions, on
 * `replan()`, and each step while a request waits for its blocks) only scan the transitions out
 * of the current motion.
 */
export class GraphPlayer {

	constructor( pkg, options = {} ) {

		this.pkg = pkg instanceof ViewerPackage ? pkg : new ViewerPackage( pkg );
		this.manifest = this.pkg.manifest;
		this.fps = this.manifest.fps;
		this.model = modelOf( this.pkg );
		this.isAvailable = options.isAvailable || null; // (transition index) -> bool
		this.onEvent = options.onEvent || null;
		this._drawingTables();
		this.world = new Float64Array( 16 );
		this._product = new Float64Array( 16 );
		this.cloudRef = { block: - 1, local: - 1 };
		this.jointRef = { block: - 1, local: - 1 };
		this.reset();

	}

	// where each spliced frame of each edge is drawn from (edge numbers as the model's)
	_drawingTables() {

		const md = this.model;
		const pkg = this.pkg;
		const m = this.manifest;
		const T = md.transitionCount;
		const E = T + md.motionCount;
		this.edgeSplice = new Int32Array( E ).fill( - 1 );
		this.edgeFrameStart = new Int32Array( E + 1 ); // edge e's spliced frames are rows edgeFrameStart[e] .. +2n-1
		for ( let e = 0; e < E; e ++ ) this.edgeFrameStart[ e + 1 ] = this.edgeFrameStart[ e ] + 2 * md.edgeHalfWidth[ e ];
		const rows = this.edgeFrameStart[ E ];
		this.splicedBlock = new Int32Array( rows ).fill( - 1 ); // the splice's block (its skeletons; its clouds with has_cloud)
		this.splicedCloud = new Uint8Array( rows ); // 1: the splice block holds this frame's deformed cloud
		this.capturedBlock = new Int32Array( rows ).fill( - 1 ); // the captured frame the spliced frame replaces
		this.capturedLocal = new Int32Array( rows ).fill( - 1 );
		const splices = m.splices || [];
		for ( let e = 0; e < E; e ++ ) {

			const n = md.edgeHalfWidth[ e ];
			if ( n === 0 ) continue;
			const owner = e < T ? m.transitions[ e ] : m.motions[ e - T ].loop;
			const s = owner.splice === null || owner.splice === undefined ? - 1 : owner.splice;
			const sp = s >= 0 ? splices[ s ] : null;
			if ( sp && sp.replaced.length !== 2 * n ) throw new Error( `splice ${ s } has ${ sp.replaced.length } frames, its edge shows ${ 2 * n }: the package is inconsistent` );
			this.edgeSplice[ e ] = sp ? s : - 1;
			for ( let k = 0; k < 2 * n; k ++ ) {

				const row = this.edgeFrameStart[ e ] + k;
				let rm, rf;
				if ( sp ) {

					rm = pkg.motionIndex.get( sp.replaced[ k ][ 0 ] );
					rf = sp.replaced[ k ][ 1 ];

				} else {

					rm = k < n ? md.edgeSource[ e ] : md.edgeTarget[ e ];
					rf = k < n ? md.edgeEntry[ e ] + k : md.edgeTo[ e ] + k - n;

				}

				if ( rm !== undefined && rf >= 0 && rf < md.frames[ rm ] ) {

					this.capturedBlock[ row ] = pkg.frameBlock[ rm ][ rf ];
					this.capturedLocal[ row ] = pkg.frameLocal[ rm ][ rf ];

				}

				if ( sp ) {

					this.splicedBlock[ row ] = pkg.spliceBlock[ s ];
					this.splicedCloud[ row ] = sp.has_cloud ? 1 : 0;

				}

			}

		}

	}

	/**
	 * Stand at `frame` of motion `mi` (index or id; default frame: its loop start, lo without a
	 * loop; no arguments: the package's start), world = identity, no request.
	 */
	reset( mi = null, frame = null ) {

		const md = this.model;
		if ( mi === null ) {

			mi = md.startMotion;
			frame = md.startFrame;

		} else {

			if ( typeof mi === 'string' ) mi = this.motionIdx( mi );
			if ( frame === null ) frame = md.hasLoop[ mi ] ? md.edgeTo[ md.loopEdge( mi ) ] : md.lo[ mi ];

		}

		this.motion = mi;
		this.frame = frame;
		this.edge = - 1;
		this.spliceFrame = 0;
		this.splice = - 1;
		this.currentEdge = - 1; // the model's number of the edge being shown (-1: a captured frame)
		this.standing = true; // false inside an edge (spliced frame k < 2n - 1 shown)
		this.standMotion = mi;
		this.standFrame = frame;
		this.world.fill( 0 );
		this.world[ 0 ] = this.world[ 5 ] = this.world[ 10 ] = this.world[ 15 ] = 1;
		this.target = - 1; // the motion a visitor asked for
		this.home = - 1; // the looped motion a motion without a loop heads for when idle
		this.planned = - 1; // the transition taken next
		this.countdown = 0; // steps until the planned transition's first frame
		this.lastLooped = md.hasLoop[ mi ] ? mi : - 1; // the motion with a loop stood in last
		this.frameCount = 0; // steps since reset
		// where plans start from (_anchor): standing motion and frame, steps until standing there
		this.anchorMotion = mi;
		this.anchorFrame = frame;
		this.anchorAhead = 0;
		this._idleHome();
		this._refs();

	}

	motionIdx( id ) {

		const i = this.pkg.motionIndex.get( id );
		if ( i === undefined ) throw new Error( `no motion ${ id } in this package` );
		return i;

	}

	/** True while a visitor's request is not fulfilled yet. */
	get pending() {

		return this.target >= 0;

	}

	/** The motion being played or, inside a transition, the one it leads to. */
	get heading() {

		const e = this.currentEdge;
		return ! this.standing && e >= 0 && e < this.model.transitionCount ? this.model.edgeTarget[ e ] : this.motion;

	}

	// the anchor of plans: standing at (m, f), or inside an edge r = span - k steps before standing at its land
	_anchor() {

		const md = this.model;
		if ( this.standing ) {

			this.anchorMotion = this.standMotion;
			this.anchorFrame = this.standFrame;
			this.anchorAhead = 0;

		} else {

			const e = this.currentEdge;
			this.anchorMotion = md.edgeTarget[ e ];
			this.anchorFrame = md.edgeLand[ e ];
			this.anchorAhead = md.edgeSpan[ e ] - this.spliceFrame;

		}

	}

	/** True when motion `mi` can be reached from here by some route (blocks still loading or not). */
	canReach( mi ) {

		if ( typeof mi === 'string' ) mi = this.motionIdx( mi );
		if ( mi === this.heading ) return true;
		this._anchor();
		return this.model.best( mi, this.anchorMotion, this.anchorFrame, this.anchorAhead ) >= 0;

	}

	/**
	 * Ask for motion `id` (index or id). A request for the motion being played (inside a
	 * transition: the one it leads to) cancels any pending one.
	 *
	 * @returns {{ok: boolean, waitFrames: number, waitSeconds: number, firstFrames: number, frameWaitFrames: number,
	 *   transition: number, route: number[], transitions: number[]}}
	 *   waitFrames: steps until the target's loop (its first frame without a loop; the spec's
	 *   wait), waitSeconds the same in seconds; frameWaitFrames: until the target's first frame;
	 *   firstFrames: until the first transition's first frame; route: the motions passed
	 *   (indices, from here to the target), transitions: the route's transitions. ok false (and
	 *   -1s) when the motion cannot be reached from here, or not yet (its blocks are loading); the
	 *   request stays pending then.
	 */
	request( id ) {

		const mi = typeof id === 'string' ? this.motionIdx( id ) : id;
		if ( mi === this.heading ) {

			this.target = - 1;
			this.home = - 1;
			this.planned = - 1;
			this._idleHome();
			return { ok: true, waitFrames: 0, waitSeconds: 0, firstFrames: 0, frameWaitFrames: 0, transition: - 1, route: [ mi ], transitions: [] };

		}

		this.target = mi;
		this.home = - 1;
		this._plan();
		const p = this.planned >= 0 ? this.model.plan( mi, this.anchorMotion, this.anchorFrame, this.anchorAhead, this.isAvailable ) : null;
		if ( ! p ) return { ok: false, waitFrames: - 1, waitSeconds: - 1, firstFrames: - 1, frameWaitFrames: - 1, transition: - 1, route: [], transitions: [] };
		const md = this.model;
		return {
			ok: true,
			waitFrames: p.wait,
			waitSeconds: p.wait / this.fps,
			firstFrames: p.firstWait,
			frameWaitFrames: p.frameWait,
			transition: p.transition,
			route: [ md.edgeSource[ p.route[ 0 ] ], ...p.route.map( ( k ) => md.edgeTarget[ k ] ) ],
			transitions: p.route,
		};

	}

	/** Plan again (when more of the package has arrived: transitions may have become available). */
	replan() {

		if ( this.target >= 0 || this.home >= 0 ) this._plan();
		else this._idleHome();

	}

	/** Cancel a pending request (keeps playing; a motion without a loop heads home). */
	cancel() {

		this.target = - 1;
		this.home = - 1;
		this.planned = - 1;
		this._idleHome();

	}

	_plan() {

		const goal = this.target >= 0 ? this.target : this.home;
		this.planned = - 1;
		if ( goal < 0 ) return;
		this._anchor();
		const md = this.model;
		const u = md.best( goal, this.anchorMotion, this.anchorFrame, this.anchorAhead, this.isAvailable );
		if ( u >= 0 ) {

			this.planned = u;
			this.countdown = this.anchorAhead + md.wait( this.anchorMotion, this.anchorFrame, md.edgeEntry[ u ] );

		}

	}

	// standing in a motion without a loop and asked for nothing: plan the way home
	_idleHome() {

		const md = this.model;
		if ( this.target >= 0 || this.home >= 0 || ! this.standing || md.hasLoop[ this.standMotion ] ) return;
		const m = this.standMotion;
		const f = this.standFrame;
		let best = - 1;
		let bestTotal = INF;
		if ( this.lastLooped >= 0 && md.best( this.lastLooped, m, f, 0, this.isAvailable ) >= 0 ) best = this.lastLooped;
		if ( best < 0 ) {

			for ( let b = 0; b < md.motionCount; b ++ ) {

				if ( b === m || ! md.hasLoop[ b ] ) continue;
				if ( md.best( b, m, f, 0, this.isAvailable ) >= 0 && md.bestTotal < bestTotal ) {

					best = b;
					bestTotal = md.bestTotal;

				}

			}

		}

		if ( best >= 0 ) {

			this.home = best;
			this._plan();

		}

	}

	/** Advance one frame. Returns this (read motion/frame/edge/spliceFrame/cloudRef/jointRef/world). */
	step() {

		const md = this.model;
		this.frameCount ++;
		if ( ! this.standing ) { // inside an edge

			if ( this.planned >= 0 ) this.countdown --;
			const e = this.currentEdge;
			const n = md.edgeHalfWidth[ e ];
			this.spliceFrame ++;
			if ( this.spliceFrame === n ) this._align( e );
			if ( this.spliceFrame === 2 * n - 1 ) this._standAfter( e );
			this._refs();
			return this;

		}

		const m = this.standMotion;
		const f = this.standFrame;
		if ( this.target >= 0 && this.planned < 0 ) this._plan(); // a plan may have become possible (blocks)
		if ( this.planned >= 0 ) this.countdown --;
		const u = this.planned;
		const leaves = u >= 0 && md.edgeSource[ u ] === m;
		const loop = md.loopEdge( m );
		if ( leaves && md.edgeEntry[ u ] === f + 1 ) {

			this._take( u );

		} else if ( loop >= 0 && md.edgeEntry[ loop ] === f + 1 && ! ( leaves && md.edgeEntry[ u ] > f + 1 ) ) {

			this._take( loop );

		} else if ( f + 1 <= md.hi[ m ] ) {

			this._show( m, f + 1 );

		} else {

			this._show( m, loop >= 0 ? md.edgeTo[ loop ] : md.lo[ m ] );
			this._idleHome(); // back at lo, a motion without a loop may now wait for an exit it had passed

		}

		this._refs();
		return this;

	}

	_show( m, f ) {

		this.motion = m;
		this.frame = f;
		this.edge = - 1;
		this.spliceFrame = 0;
		this.splice = - 1;
		this.currentEdge = - 1;
		this.standing = true;
		this.standMotion = m;
		this.standFrame = f;
		if ( this.model.hasLoop[ m ] ) this.lastLooped = m;

	}

	_take( e ) {

		const md = this.model;
		const T = md.transitionCount;
		if ( e < T ) {

			this.planned = - 1;
			this._emit( 'switch-start', e );

		}

		this.currentEdge = e;
		this.edge = e < T ? e : - ( e - T + 2 );
		this.spliceFrame = 0;
		this.frame = - 1;
		this.splice = this.edgeSplice[ e ];
		this.motion = md.edgeTarget[ e ];
		this.standing = false;
		if ( md.edgeHalfWidth[ e ] === 0 ) {

			this._align( e );
			this.frame = md.edgeTo[ e ];
			this._standAfter( e );

		}

	}

	_standAfter( e ) {

		const md = this.model;
		const b = md.edgeTarget[ e ];
		this.standing = true;
		this.standMotion = b;
		this.standFrame = md.edgeLand[ e ];
		if ( md.hasLoop[ b ] ) this.lastLooped = b;
		if ( md.edgeSource[ e ] !== b ) { // the end of a transition

			if ( this.target === b ) {

				this.target = - 1;
				this._emit( 'arrive', e );

			}

			if ( this.home === b ) this.home = - 1;
			if ( this.target >= 0 || this.home >= 0 ) {

				this._plan();

			} else {

				this.planned = - 1;
				this._idleHome();

			}

		}

	}

	// world = world * alignment(e): the edge target's coordinates mapped into its source's
	_align( e ) {

		const a = this.model.edgeMatrix[ e ];
		if ( ! a ) return;
		const w = this.world;
		const o = this._product;
		for ( let c = 0; c < 4; c ++ ) for ( let r = 0; r < 4; r ++ ) {

			let v = 0;
			for ( let k = 0; k < 4; k ++ ) v += w[ k * 4 + r ] * a[ c * 4 + k ];
			o[ c * 4 + r ] = v;

		}

		w.set( o );

	}

	// cloudRef / jointRef of the shown frame. A spliced frame is drawn from its splice's block
	// (skeleton; cloud too when the splice has deformed clouds, else the captured frame it
	// replaces); while that block has not arrived, or for an edge without a splice, the captured
	// frame it replaces is shown whole (same timing, no spliced pose).
	_refs() {

		const pkg = this.pkg;
		if ( this.frame >= 0 ) {

			this.cloudRef.block = this.jointRef.block = pkg.frameBlock[ this.motion ][ this.frame ];
			this.cloudRef.local = this.jointRef.local = pkg.frameLocal[ this.motion ][ this.frame ];
			return;

		}

		const k = this.spliceFrame;
		const row = this.edgeFrameStart[ this.currentEdge ] + k;
		const sb = this.splicedBlock[ row ];
		if ( sb >= 0 && pkg.blocks[ sb ] !== null ) {

			this.jointRef.block = sb;
			this.jointRef.local = k;
			this.cloudRef.block = this.splicedCloud[ row ] ? sb : this.capturedBlock[ row ];
			this.cloudRef.local = this.splicedCloud[ row ] ? k : this.capturedLocal[ row ];

		} else {

			this.cloudRef.block = this.jointRef.block = this.capturedBlock[ row ];
			this.cloudRef.local = this.jointRef.local = this.capturedLocal[ row ];

		}

	}

	_emit( type, transition ) {

		if ( this.onEvent ) this.onEvent( { type, transition, motion: this.model.edgeTarget[ transition ], frameCount: this.frameCount } );

	}

}

function columnMajor( rows ) {

	const m = new Float64Array( 16 );
	for ( let r = 0; r < 4; r ++ ) for ( let c = 0; c < 4; c ++ ) m[ c * 4 + r ] = rows[ r ][ c ];
	return m;

}

// one model per package (requestWaits is called for many pairs)
const models = new WeakMap();

function modelOf( pkg ) {

	let md = models.get( pkg );
	if ( ! md ) {

		md = modelFromManifest( pkg.manifest );
		models.set( pkg, md );

	}

	return md;

}

/**
 * Waits of a request for `to` made at every tap moment of `from`'s idle playing (docs "Switch
 * latency": each step of one pass of its loop, or standing at each frame lo..hi without a loop),
 * in the order of `PlaybackModel.taps`; Infinity where `to` cannot be reached. Steps until the
 * target's loop (the request's waitFrames), or with `{ frame: true }` until its first frame
 * (frameWaitFrames). `pkg`: a ViewerPackage (or a GraphPlayer); motions by index or id.
 */
export function requestWaits( pkg, from, to, { frame = false } = {} ) {

	const p = pkg instanceof GraphPlayer ? pkg.pkg : pkg;
	const md = modelOf( p );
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

// A viewer package held in the page: the manifest's frame lookup tables and the blocks that are
// resident, with the memory they take (a streamed package evicts blocks and fetches them again,
// block-loader.js). Nothing here allocates per frame: frame lookups read typed arrays made once.

import { parseManifest, blockViews, indexBytes } from './codec.js';

// arrivals the recent download rate is measured over: 32 blocks are about 7 MB of session-20
// (1 s at 50 Mbit/s), long enough to smooth one slow block, short enough to follow the network
const RATE_SAMPLES = 32;

/**
 * A package in the page: the manifest plus the blocks that have arrived, kept as downloaded.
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
		// memory the resident blocks hold (their bytes and the colour-run index), and
		// which blocks have arrived at least once (a streamed package evicts and fetches again)
		this.blockMemory = new Float64Array( m.blocks.length );
		this.residentBytes = 0;
		this.seen = new Uint8Array( m.blocks.length );
		this.flying = new Uint8Array( m.blocks.length ); // blocks a streaming loader is fetching now
		this.seenCount = 0;
		this._wakers = [];
		// the network as the loader saw it: bytes fetched and the time at least one fetch was on its way
		// (and, for the recent rate, both at each of the last arrivals: a ring of RATE_SAMPLES)
		this.download = { bytes: 0, busyMs: 0, since: 0, flying: 0, ring: new Float64Array( 2 * RATE_SAMPLES ), count: 0 };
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
	 * Keep block `index` from its bytes (ArrayBuffer or Uint8Array) as it was downloaded: views
	 * of its sections (`blockViews`), decoded a frame at a time when shown (`decodeFrame`).
	 */
	setBlock( index, data ) {

		const info = this.manifest.blocks[ index ];
		const block = { index, info, ...blockViews( this.manifest, index, data ) };

		for ( let f = 0; f < block.frames; f ++ ) {

			const n = block.offsets[ f + 1 ] - block.offsets[ f ];
			if ( n > this.maxPointsPerFrame ) this.maxPointsPerFrame = n;

		}

		if ( this.blocks[ index ] !== null ) this.dropBlock( index );
		this.loadedCount ++;
		this.blocks[ index ] = block;
		const held = block.bytes.byteLength + indexBytes( info );
		this.blockMemory[ index ] = held;
		this.residentBytes += held;
		if ( ! this.seen[ index ] ) {

			this.seen[ index ] = 1;
			this.seenCount ++;

		}

		return block;

	}

	/** What block `index` takes in memory once here: its bytes and the colour-run index. */
	memoryOf( index ) {

		const info = this.manifest.blocks[ index ];
		return info.bytes + indexBytes( info );

	}

	/** Forget block `index` (a streamed package evicts blocks far from the figure; fetched again when needed). */
	dropBlock( index ) {

		if ( this.blocks[ index ] === null ) return;
		this.blocks[ index ] = null;
		this.loadedCount --;
		this.residentBytes -= this.blockMemory[ index ];
		this.blockMemory[ index ] = 0;

	}

	/** Note that a fetch ended with `bytes` (0: failed) and whether none is on its way any more. */
	fetchEnded( bytes ) {

		const d = this.download;
		const now = performance.now();
		d.bytes += bytes;
		if ( -- d.flying === 0 ) d.busyMs += now - d.since;
		if ( bytes > 0 ) {

			const k = 2 * ( d.count ++ % RATE_SAMPLES );
			d.ring[ k ] = d.busyMs + ( d.flying > 0 ? now - d.since : 0 );
			d.ring[ k + 1 ] = d.bytes;

		}

	}

	fetchStarted() {

		if ( this.download.flying ++ === 0 ) this.download.since = performance.now();

	}

	/**
	 * Bytes a second the last RATE_SAMPLES blocks arrived at while fetches were on their way (the
	 * network now, not at the start; fewer blocks, all of them; 0: nothing measured yet).
	 */
	downloadRate() {

		const d = this.download;
		if ( d.count === 0 ) return 0;
		const newest = 2 * ( ( d.count - 1 ) % RATE_SAMPLES );
		const oldest = d.count > RATE_SAMPLES ? 2 * ( d.count % RATE_SAMPLES ) : - 1;
		const ms = d.ring[ newest ] - ( oldest >= 0 ? d.ring[ oldest ] : 0 );
		const bytes = d.ring[ newest + 1 ] - ( oldest >= 0 ? d.ring[ oldest + 1 ] : 0 );
		return ms > 0 ? bytes / ( ms / 1000 ) : 0;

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

}

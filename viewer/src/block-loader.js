// Fetching a viewer package over the network: the manifest, then its blocks, either all in
// manifest order or by need within a memory budget (issue 16; the order comes from
// block-order.js). The network is reached only through the `fetch` function handed in.

import { ViewerPackage } from './viewer-package.js';

/**
 * Fetch a package progressively: the manifest, then the blocks in manifest order (the first
 * motion's loop first), calling `onBlock(index, pkg)` as each arrives.
 *
 * @param {string} baseUrl URL of the folder holding manifest.json (ends with '/'), or of the manifest itself.
 * @param {object} [options] { fetch, onManifest(pkg), onBlock(index, pkg), concurrency (2), manifestUrl,
 *   waitRetry(err) -> Promise: called when a block's fetch fails without an HTTP answer (network
 *   lost); the block is fetched again once it resolves. Without it the error is thrown. }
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
			pkg.setBlock( i, data );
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
	const flying = pkg.flying; // 1: on its way
	let flyingBytes = 0;

	// what a block takes once here (its bytes and colour-run index: blocks are kept as downloaded)
	const estimate = ( i ) => pkg.memoryOf( i );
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
				pkg.setBlock( i, data );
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

// The bytes of block i, fetched again and again while `options.waitRetry` allows after a network
// loss. Both loaders use it.
async function fetchBlock( pkg, base, fetchFn, options, i ) {

	const url = base + pkg.manifest.blocks[ i ].file;
	for ( ;; ) {

		let data;
		pkg.fetchStarted();
		try {

			const r = await fetchFn( url );
			if ( ! r.ok ) throw httpError( r, url );
			data = await r.arrayBuffer();

		} catch ( err ) {

			pkg.fetchEnded( 0 );
			if ( err.status || ! options.waitRetry ) throw err;
			await options.waitRetry( err );
			continue;

		}

		pkg.fetchEnded( data.byteLength );
		return data;

	}

}

function httpError( res, url ) {

	const err = new Error( `HTTP ${ res.status } for ${ url }` );
	err.status = res.status;
	return err;

}

// Decoding arrived blocks in a Web Worker (decode-worker.js), so an arriving block does not hold
// up a frame; where module workers are unavailable, or the worker dies, on the main thread.

import { decodeBlock } from './codec.js';

/**
 * A `decode(index, buffer, pkg)` function for `loadPackage` that decodes in a worker, or
 * undefined when no worker can be started (loadPackage then decodes on this thread).
 * `onWhere('worker' | 'main')` is told where blocks are decoded, and again if the worker fails.
 */
export function workerDecoder( onWhere ) {

	let worker;
	try {

		worker = new Worker( new URL( './decode-worker.js', import.meta.url ), { type: 'module' } );

	} catch {

		return undefined;

	}

	const waiting = new Map();
	let nextId = 0;
	let sentManifest = false;
	let broken = false;
	const onMain = ( w ) => {

		try {

			w.resolve( { buffer: w.buffer, ...decodeBlock( w.manifest, w.index, w.buffer ) } );

		} catch ( err ) {

			w.reject( err );

		}

	};
	worker.onmessage = ( event ) => {

		const d = event.data;
		const w = waiting.get( d.id );
		waiting.delete( d.id );
		if ( d.error ) w.reject( new Error( d.error ) );
		else w.resolve( d );

	};
	// the worker could not start (or died): decode here, the page keeps working
	worker.onerror = () => {

		broken = true;
		onWhere( 'main' );
		for ( const w of waiting.values() ) onMain( w );
		waiting.clear();

	};
	onWhere( 'worker' );
	return ( index, buffer, p ) => new Promise( ( resolve, reject ) => {

		const w = { resolve, reject, index, buffer, manifest: p.manifest };
		if ( broken ) return onMain( w );
		const id = nextId ++;
		waiting.set( id, w );
		// a copy goes to the worker (well under a millisecond), so a failing worker loses nothing
		const copy = buffer.slice( 0 );
		worker.postMessage( { id, index, buffer: copy, manifest: sentManifest ? undefined : p.manifest }, [ copy ] );
		sentManifest = true;

	} );

}

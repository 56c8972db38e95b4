// Offline replay, the page's side. The service worker (viewer/sw.js) is the only owner of the
// cache: it keeps what the page fetches through it and serves it when the network is gone. The
// page registers it, tells it which URLs it had fetched before the worker controlled the page
// (the first visit: the share's metadata, the manifest, the first blocks, the page itself), and
// learns from a response's `x-kinegraph-cache: hit` header that the worker answered from its cache.

export const FROM_CACHE_HEADER = 'x-kinegraph-cache';

export class OfflineCopy {

	constructor() {

		this.fetched = new Set(); // URLs answered with 200 on this visit
		this.kept = new Set(); // those the service worker said it holds
		this.fromCache = false; // some answer came from the service worker's cache (no network)

	}

	/** fetch `url`; a network failure is thrown with `offline: true` (no copy to fall back on either). */
	async fetch( url ) {

		let res;
		try {

			res = await fetch( url, { cache: 'no-cache' } );

		} catch ( err ) {

			err.offline = true;
			throw err;

		}

		if ( res.headers.get( FROM_CACHE_HEADER ) === 'hit' ) this.fromCache = true;
		if ( res.ok ) this.fetched.add( url );
		return res;

	}

	/** Register the service worker (once the first loop plays, so its install does not compete with the first frames). */
	register( pageUrl ) {

		this.fetched.add( pageUrl ); // the page itself, for an offline reload
		if ( 'serviceWorker' in navigator ) navigator.serviceWorker.register( 'sw.js', { scope: './' } ).catch( () => {} );

	}

	/**
	 * Ask the service worker to keep every URL fetched so far (what went through it is kept
	 * already; it skips what it holds). Resolves true once it holds them all, false without a
	 * service worker or when it could not (private mode, quota: playing still works).
	 */
	async keep() {

		if ( ! ( 'serviceWorker' in navigator ) ) return false;
		const reg = await navigator.serviceWorker.ready;
		const urls = [ ...this.fetched ].filter( ( u ) => ! this.kept.has( u ) );
		if ( ! urls.length ) return true;
		const ok = await new Promise( ( resolve ) => {

			const channel = new MessageChannel();
			channel.port1.onmessage = ( event ) => resolve( event.data.ok === true );
			reg.active.postMessage( { type: 'keep', urls }, [ channel.port2 ] );

		} );
		if ( ok ) for ( const u of urls ) this.kept.add( u );
		return ok;

	}

}

/** Resolves when the network is back ('online'), or after `ms` to try again (3 s). */
export function networkBack( ms = 3000 ) {

	return new Promise( ( resolve ) => {

		const done = () => {

			window.removeEventListener( 'online', done );
			clearTimeout( timer );
			resolve();

		};
		const timer = setTimeout( done, ms );
		window.addEventListener( 'online', done );

	} );

}

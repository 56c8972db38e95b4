// kinegraph viewer service worker: once an animation has been seen, it plays again offline.
//
// It is the only owner of the cache. The app files are cached at install (APP_FILES: every file
// the viewer ships); what a visit loads goes to the data cache ("kinegraph-data-v1") as it passes
// through here: the page itself, the share's metadata, the manifest, the package blocks. Package
// blocks (versioned URLs, never changed) come from the cache first; the rest goes to the network
// first and falls back to the cache without one (such an answer carries `x-kinegraph-cache: hit`).
// A share that is gone (404 or 410) is forgotten. What the page fetched before this worker
// controlled it (the first visit) the page hands over with a 'keep' message (src/offline.js).

const APP_CACHE = 'kinegraph-app-v1';
const DATA_CACHE = 'kinegraph-data-v1';
const APP_FILES = [
	'styles.css',
	'manifest.webmanifest',
	'icons/icon.svg',
	'icons/icon-192.png',
	'icons/icon-512.png',
	'icons/icon-512-maskable.png',
	'src/app.js',
	'src/block-loader.js',
	'src/block-order.js',
	'src/codec.js',
	'src/frame-stats.js',
	'src/graph-player.js',
	'src/kiosk.js',
	'src/min-heap.js',
	'src/motion-buttons.js',
	'src/offline.js',
	'src/playback-model.js',
	'src/player.js',
	'src/scanner-panel.js',
	'src/switch-forecast.js',
	'src/viewer-handle.js',
	'src/viewer-package.js',
	'src/cloud-view.js',
	'src/body-figure.js',
	'src/follow.js',
	'src/i18n.js',
	'src/qr.js',
	'node_modules/three/build/three.module.min.js',
	'node_modules/three/build/three.core.min.js',
	'node_modules/three/examples/jsm/controls/OrbitControls.js',
	'node_modules/jsqr/dist/jsQR.js',
];

self.addEventListener( 'install', ( event ) => {

	event.waitUntil( caches.open( APP_CACHE ).then( ( c ) => c.addAll( APP_FILES ) ).then( () => self.skipWaiting() ) );

} );

self.addEventListener( 'activate', ( event ) => {

	event.waitUntil( caches.keys()
		.then( ( keys ) => Promise.all( keys.filter( ( k ) => k.startsWith( 'kinegraph-' ) && k !== APP_CACHE && k !== DATA_CACHE ).map( ( k ) => caches.delete( k ) ) ) )
		.then( () => self.clients.claim() ) );

} );

function isBlock( url ) {

	return url.pathname.includes( '/package/' ) && url.pathname.endsWith( '.bin' ) && url.searchParams.has( 'v' );

}

// cache writes may fail (private mode, quota): playing still works, only offline replay does not
async function keepCopy( url, response ) {

	try {

		const c = await caches.open( DATA_CACHE );
		await c.put( url, response );

	} catch { /* not kept */ }

}

// a share answered 404 or 410 is gone: its copies (metadata, manifest, blocks, the page) go too
async function forgetShare( url ) {

	const m = /\/api\/v1\/public\/([^/?]+)/.exec( url.pathname );
	if ( ! m ) return;
	try {

		const c = await caches.open( DATA_CACHE );
		for ( const req of await c.keys() ) {

			if ( req.url.includes( `/public/${ m[ 1 ] }` ) || req.url.endsWith( `/v/${ decodeURIComponent( m[ 1 ] ) }` ) ) await c.delete( req );

		}

	} catch { /* nothing cached */ }

}

// the cached answer, marked so the page knows it plays a copy
function marked( hit ) {

	const headers = new Headers( hit.headers );
	headers.set( 'x-kinegraph-cache', 'hit' );
	return new Response( hit.body, { status: hit.status, statusText: hit.statusText, headers } );

}

// the answer goes to the page at once; its copy is written meanwhile (`event.waitUntil`): a block
// waited for its cache write before, which on a busy tablet delayed every block
async function networkFirst( event, request, keep ) {

	let res;
	try {

		res = await fetch( request );

	} catch ( err ) {

		const hit = await caches.match( request.url, { ignoreVary: true } );
		if ( hit ) return marked( hit );
		throw err;

	}

	if ( res.ok && keep ) event.waitUntil( keepCopy( request.url, res.clone() ) );
	else if ( res.status === 404 || res.status === 410 ) await forgetShare( new URL( request.url ) );
	return res;

}

async function cacheFirst( event, request ) {

	const hit = await caches.match( request.url, { ignoreVary: true } );
	if ( hit ) return hit;
	const res = await fetch( request );
	if ( res.ok ) event.waitUntil( keepCopy( request.url, res.clone() ) );
	return res;

}

// the page's 'keep' message: URLs it fetched before this worker controlled it; answers { ok }
async function keepAll( urls ) {

	const c = await caches.open( DATA_CACHE );
	for ( const u of urls ) {

		if ( await c.match( u, { ignoreVary: true } ) ) continue;
		const res = await fetch( u, { cache: 'force-cache' } ); // usually still in the HTTP cache
		if ( ! res.ok ) return false;
		await c.put( u, res );

	}

	return true;

}

self.addEventListener( 'message', ( event ) => {

	const d = event.data;
	if ( ! d || d.type !== 'keep' || ! event.ports[ 0 ] ) return;
	const port = event.ports[ 0 ];
	event.waitUntil( keepAll( d.urls ).catch( () => false ).then( ( ok ) => port.postMessage( { ok } ) ) );

} );

async function staleWhileRevalidate( request ) {

	const c = await caches.open( APP_CACHE );
	const hit = await c.match( request, { ignoreVary: true } );
	const fresh = fetch( request ).then( ( res ) => {

		if ( res.ok ) c.put( request, res.clone() );
		return res;

	} );
	if ( hit ) {

		fresh.catch( () => {} );
		return hit;

	}

	return fresh;

}

self.addEventListener( 'fetch', ( event ) => {

	const request = event.request;
	if ( request.method !== 'GET' ) return;
	const url = new URL( request.url );
	if ( url.origin !== self.location.origin ) return;
	if ( isBlock( url ) ) {

		event.respondWith( cacheFirst( event, request ) );

	} else if ( request.mode === 'navigate' || url.pathname.startsWith( '/api/v1/public/' ) ) {

		event.respondWith( networkFirst( event, request, true ) ); // the page and its share: kept for offline replay

	} else if ( url.pathname.startsWith( '/api/' ) ) {

		event.respondWith( networkFirst( event, request, false ) );

	} else if ( url.pathname.startsWith( new URL( './', self.location ).pathname ) ) {

		event.respondWith( staleWhileRevalidate( request ) );

	}

} );

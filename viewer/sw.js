// kinegraph viewer service worker: once an animation has been seen, it plays again offline.
//
// The app files are cached at install; the page caches the share's metadata, manifest and
// blocks itself as it loads them (cache "kinegraph-data-v1"). Here: package blocks (versioned
// URLs) come from the cache first; everything else goes to the network first and falls back to
// the cache when there is none.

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
	'src/player.js',
	'src/cloud-view.js',
	'src/body-figure.js',
	'src/follow.js',
	'src/decode-worker.js',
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

async function networkFirst( request ) {

	try {

		const res = await fetch( request );
		if ( res.ok && request.mode === 'navigate' ) {

			const c = await caches.open( DATA_CACHE );
			await c.put( request.url, res.clone() );

		}

		return res;

	} catch ( err ) {

		const hit = await caches.match( request.url, { ignoreVary: true } );
		if ( hit ) return hit;
		throw err;

	}

}

async function cacheFirst( request ) {

	const hit = await caches.match( request.url, { ignoreVary: true } );
	return hit || fetch( request );

}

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

		event.respondWith( cacheFirst( request ) );

	} else if ( request.mode === 'navigate' || url.pathname.startsWith( '/api/' ) ) {

		event.respondWith( networkFirst( request ) );

	} else if ( url.pathname.startsWith( new URL( './', self.location ).pathname ) ) {

		event.respondWith( staleWhileRevalidate( request ) );

	}

} );

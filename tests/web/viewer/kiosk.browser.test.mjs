// The kiosk-ready viewer (issue 15, item 3) in real headless Chromium against the stand-in server
// with the fixture package (three motions; m1 -> m3 only through m2):
// - a web app manifest a tablet installs full screen in landscape, with icons that load;
// - the screen is kept on while playing (Screen Wake Lock; a recording fake of navigator.wakeLock,
//   since headless Chromium has no screen to keep on): held while playing, released on pause,
//   asked for again on play and when the page is shown again after the browser dropped it;
// - the attract mode, on a fake clock (performance.now, which the viewer times touches with, jumped
//   forward by the test; the figure's own playing, driven by requestAnimationFrame, in real time):
//   after the idle time the figure tours every motion through the graph, a touch hands control
//   back at once and nothing is asked for on the visitor's behalf after it;
// - a motion that cannot be reached yet says so on its button while its blocks are held back.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { REPO, makeFixture } from './fixture.mjs';
import { startServer } from './server.mjs';
import { launch, tabletContext } from './browser.mjs';

const ART = join( REPO, 'artifacts', 'viewer' );
const TOKEN = 'tok_kiosk_0123456789abcdef';
const WAIT = { timeout: 30000 }; // conditions, never sleeps: generous for a busy 2-core machine
let fixture, server, browser;

before( async () => {

	mkdirSync( ART, { recursive: true } );
	fixture = makeFixture( 600 );
	server = await startServer( { [ TOKEN ]: { dir: fixture.dir, name: 'Kiosk', motions: [ { id: 'm1', name: 'wave' }, { id: 'm2', name: 'sway' }, { id: 'm3', name: 'reach' } ] } } );
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	if ( server ) await server.close();
	if ( fixture ) fixture.cleanup();

} );

// navigator.wakeLock replaced by a fake that records what the page asks for
function fakeWakeLock() {

	const log = [];
	let current = null;
	const sentinel = () => {

		const s = new EventTarget();
		s.released = false;
		s.type = 'screen';
		s.release = async () => {

			if ( s.released ) return;
			s.released = true;
			log.push( 'release' );
			if ( current === s ) current = null;
			s.dispatchEvent( new Event( 'release' ) );

		};
		return s;

	};
	Object.defineProperty( navigator, 'wakeLock', { configurable: true, value: {
		request: async ( type ) => {

			log.push( `request ${ type }` );
			current = sentinel();
			return current;

		},
	} } );
	// what the browser does when the page is hidden: it drops the lock itself
	globalThis.__wake = { log, drop: () => current && current.release(), held: () => current !== null && ! current.released };
	// the fake clock: performance.now() plus what the test has jumped forward
	const now = performance.now.bind( performance );
	let skipped = 0;
	performance.now = () => now() + skipped;
	globalThis.__fastForward = ( ms ) => ( skipped += ms );

}

test( 'manifest, wake lock while playing, attract tour handed back by a touch', { timeout: 120000 }, async () => {

	const context = await tabletContext( browser );
	await context.addInitScript( fakeWakeLock );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	try {

		await page.goto( `${ server.url }/v/${ TOKEN }?attract=60&attract_dwell=5` );

		// the manifest: full screen, landscape, icons that load as images
		const href = await page.getAttribute( 'link[rel=manifest]', 'href' );
		const mUrl = new URL( href, await page.evaluate( () => document.baseURI ) ).href;
		const res = await fetch( mUrl );
		assert.equal( res.headers.get( 'content-type' ), 'application/manifest+json' );
		const manifest = await res.json();
		assert.equal( manifest.display, 'fullscreen' );
		assert.equal( manifest.orientation, 'landscape' );
		assert.ok( manifest.icons.some( ( i ) => i.sizes === '512x512' && i.purpose === 'maskable' ) );
		for ( const size of [ '192x192', '512x512' ] ) {

			const icon = manifest.icons.find( ( i ) => i.sizes === size );
			const loaded = await page.evaluate( async ( src ) => {

				const img = new Image();
				img.src = src;
				await img.decode();
				return `${ img.naturalWidth }x${ img.naturalHeight }`;

			}, new URL( icon.src, mUrl ).href );
			assert.equal( loaded, size );

		}

		assert.doesNotMatch( await page.getAttribute( 'meta[name=viewport]', 'content' ), /user-scalable=no|maximum-scale/ );

		// wake lock: held once playing; released on pause, held again on play
		await page.waitForFunction( () => globalThis.kinegraph.state.phase === 'playing' && globalThis.kinegraph.state.blocksLoaded === globalThis.kinegraph.state.blocks, null, WAIT );
		await page.waitForFunction( () => globalThis.__wake.held() && globalThis.kinegraph.state.wakeLock === 'held', null, WAIT );
		await page.locator( '#pause' ).tap();
		await page.waitForFunction( () => ! globalThis.__wake.held() && globalThis.kinegraph.state.wakeLock === 'off', null, WAIT );
		await page.locator( '#pause' ).tap();
		await page.waitForFunction( () => globalThis.__wake.held(), null, WAIT );
		// hidden: the browser drops the lock; shown again: the viewer asks for it again
		await page.evaluate( () => {

			globalThis.__wake.drop();
			Object.defineProperty( document, 'visibilityState', { configurable: true, get: () => 'visible' } );
			document.dispatchEvent( new Event( 'visibilitychange' ) );

		} );
		await page.waitForFunction( () => globalThis.__wake.held() && globalThis.kinegraph.state.wakeLock === 'held', null, WAIT );
		assert.deepEqual( await page.evaluate( () => globalThis.__wake.log ), [ 'request screen', 'release', 'request screen', 'release', 'request screen' ] );

		// attract: nothing happens before the idle time has passed since the last touch
		await page.locator( '#view' ).tap();
		await page.evaluate( () => globalThis.__fastForward( 30000 ) );
		await page.waitForFunction( ( n ) => globalThis.kinegraph.state.framesPlayed > n + 10, await page.evaluate( () => globalThis.kinegraph.state.framesPlayed ), WAIT );
		assert.equal( await page.evaluate( () => globalThis.kinegraph.state.attract ), false );
		assert.equal( await page.isHidden( '#attract' ), true );

		// after it the figure tours the motions: m1 -> m2 -> m3 (through m2) -> m1, each shown in turn
		await page.evaluate( () => globalThis.__fastForward( 31000 ) );
		await page.waitForFunction( () => globalThis.kinegraph.state.attract, null, WAIT );
		assert.equal( await page.isVisible( '#attract' ), true );
		assert.match( await page.textContent( '#attract' ), /Touch the screen/ );
		const visited = new Set( [ await page.evaluate( () => globalThis.kinegraph.state.motion ) ] );
		for ( let hop = 0; hop < 3; hop ++ ) {

			const before = await page.evaluate( () => globalThis.kinegraph.state.attractRequests );
			await page.waitForFunction( ( n ) => globalThis.kinegraph.state.attractRequests > n, before, WAIT );
			const asked = await page.evaluate( () => globalThis.kinegraph.state.lastRequest.motion );
			await page.waitForFunction( ( id ) => globalThis.kinegraph.state.lastArrival && globalThis.kinegraph.state.lastArrival.motion === id, asked, WAIT );
			visited.add( asked );
			await page.evaluate( () => globalThis.__fastForward( 5500 ) ); // the dwell
			if ( visited.size === 3 ) break;

		}

		assert.deepEqual( [ ...visited ].sort(), [ 'm1', 'm2', 'm3' ], 'the tour shows every motion' );
		await page.screenshot( { path: join( ART, 'kiosk-attract.png' ) } );

		// a touch hands control back: the note goes, no request is made for the visitor
		await page.locator( '#view' ).tap();
		assert.equal( await page.evaluate( () => globalThis.kinegraph.state.attract ), false );
		assert.equal( await page.isHidden( '#attract' ), true );
		const asked = await page.evaluate( () => globalThis.kinegraph.state.attractRequests );
		await page.evaluate( () => globalThis.__fastForward( 20000 ) );
		await page.waitForFunction( ( n ) => globalThis.kinegraph.state.framesPlayed > n + 30, await page.evaluate( () => globalThis.kinegraph.state.framesPlayed ), WAIT );
		assert.equal( await page.evaluate( () => globalThis.kinegraph.state.attractRequests ), asked );
		assert.equal( await page.evaluate( () => globalThis.kinegraph.state.attract ), false );
		assert.deepEqual( errors, [] );

	} catch ( err ) {

		const st = await page.evaluate( () => { const s = globalThis.kinegraph.state; return { phase: s.phase, frames: s.framesPlayed, attract: s.attract, req: s.attractRequests, last: s.lastRequest, arr: s.lastArrival, motion: s.motion, paused: s.paused, now: performance.now() }; } ).catch( ( e ) => e.message );
		throw new Error( `${ err.stack }\nviewer state: ${ JSON.stringify( st ) }` );

	} finally {

		await context.close();

	}

} );

test( 'a motion that cannot be reached yet says so on its button', { timeout: 60000 }, async () => {

	const context = await tabletContext( browser, { locale: 'ja-JP' } );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	// let only the first motion's blocks (and its loop splice) through: the other motions and the
	// transitions to them are not here yet
	const manifest = JSON.parse( readFileSync( join( fixture.dir, 'manifest.json' ), 'utf8' ) );
	const first = manifest.motions[ 0 ];
	const through = new Set( manifest.blocks.filter( ( b ) => b.holds.motion === first.id || ( b.holds.kind === 'splice' && first.loop && b.holds.splice === first.loop.splice ) ).map( ( b ) => b.file ) );
	const held = [];
	let open = false;
	await page.route( /\/package\/[^/?]+\.bin/, ( route ) => {

		if ( open || through.has( new URL( route.request().url() ).pathname.split( '/' ).pop() ) ) return route.continue();
		held.push( route );

	} );
	try {

		await page.goto( `${ server.url }/v/${ TOKEN }?attract=0` );
		await page.waitForFunction( () => globalThis.kinegraph.state.phase === 'playing', null, WAIT );
		await page.waitForFunction( () => document.querySelectorAll( '#motions button[data-note]' ).length === 2, null, WAIT );
		const notes = await page.$$eval( '#motions button', ( bs ) => bs.map( ( b ) => ( { motion: b.dataset.motion, note: b.dataset.note || '', title: b.title, shown: getComputedStyle( b, '::after' ).content } ) ) );
		assert.deepEqual( notes.filter( ( n ) => n.note ).map( ( n ) => n.motion ), [ 'm2', 'm3' ], JSON.stringify( notes ) );
		assert.equal( notes[ 0 ].shown, 'none', 'the playing motion has no note' );
		for ( const n of notes.filter( ( x ) => x.note ) ) {

			assert.equal( n.title, n.note );

			assert.match( n.note, /読み込み中/ );
			assert.equal( n.shown, JSON.stringify( n.note ), 'the note is drawn on the button' );

		}

		await page.screenshot( { path: join( ART, 'kiosk-not-yet.png' ) } );
		open = true;
		for ( const r of held.splice( 0 ) ) await r.continue();
		await page.waitForFunction( () => [ ...document.querySelectorAll( '#motions button' ) ].every( ( b ) => ! b.disabled && ! b.dataset.note && getComputedStyle( b, '::after' ).content === 'none' ), null, WAIT );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

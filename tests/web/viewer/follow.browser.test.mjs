// The camera follows a figure that wanders over the floor (floor alignment), in the tablet
// viewer and in the editor's animation preview, in real headless Chromium; and the follow's
// spring itself (viewer/src/follow.js) in Node.
//
// The package (make_walk_fixture.py) is a figure stepping from side to side; each transition's
// floor alignment carries it about a metre further, so tapping the motions in turn walks it
// several metres over the floor. After every arrival its centre must project near the middle of
// the canvas, and a user's orbit must be kept while the camera is carried along.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, readFileSync, rmSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, extname, normalize } from 'node:path';
import { HERE, PYTHON, REPO } from './fixture.mjs';
import { startServer } from './server.mjs';
import { launch, tabletContext } from './browser.mjs';
import { FigureFollow, SMOOTH_TIME } from '../../../viewer/src/follow.js';

const ART = join( REPO, 'artifacts', 'viewer' );
const TOKEN = 'tok_walk_0123456789abcdef';
const CENTRAL = 0.6; // |NDC x|, |NDC y| of the figure's centre: inside the central part of the canvas
const WAIT = { timeout: 30000 }; // a condition, not a sleep: generous for a busy 2-core machine

let dir, made, server, browser;

before( async () => {

	mkdirSync( ART, { recursive: true } );
	dir = mkdtempSync( join( tmpdir(), 'kg-walk-' ) );
	const out = execFileSync( PYTHON, [ join( HERE, 'make_walk_fixture.py' ), dir ], { encoding: 'utf8', stdio: [ 'ignore', 'pipe', 'inherit' ] } );
	made = JSON.parse( out.trim().split( '\n' ).pop() );
	server = await startServer( { [ TOKEN ]: { dir, name: 'Side steps', motions: made.motions.map( ( id ) => ( { id, name: `walk ${ id }` } ) ) } } );
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	if ( server ) await server.close();
	if ( dir ) rmSync( dir, { recursive: true, force: true } );

} );

// ---------------------------------------------------------------- the spring (Node)

const IDENTITY = Float64Array.of( 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 );

/** A package of one block holding one skeleton whose root we move by hand. */
function onePoseFollow() {

	const joints = new Float32Array( 2 * 3 );
	const pkg = { manifest: { joint_names: [ 'Spine', 'HipCenter' ] }, jointCount: 2, blocks: [ { joints } ] };
	const ref = { block: 0, local: 0 };
	const setRoot = ( x, y, z ) => joints.set( [ x, y, z ], 3 ); // HipCenter is joint 1 here
	return { follow: new FigureFollow( pkg ), ref, setRoot };

}

/** Follow a root walking at 1 m/s along x for 1 s, then standing, drawn at `hz`; spring x at the given times. */
function walkAt( hz, times ) {

	const { follow, ref, setRoot } = onePoseFollow();
	setRoot( 0, 1, 2.5 );
	follow.place( ref, IDENTITY );
	const cam = { x: 0, y: 1.25, z: - 0.9 };
	const target = { x: 0, y: 1, z: 2.5 };
	const out = [];
	let k = 0;
	let overshoot = 0;
	for ( let i = 1; i <= Math.round( hz * times[ times.length - 1 ] ); i ++ ) {

		const t = i / hz;
		const goal = Math.min( t, 1 );
		setRoot( goal, 1, 2.5 );
		follow.update( ref, IDENTITY, 1 / hz, cam, target );
		overshoot = Math.max( overshoot, follow.x - goal );
		if ( Math.abs( t - times[ k ] ) < 1e-9 ) out[ k ++ ] = follow.x;

	}

	return { x: out, cam, target, overshoot, follow };

}

test( 'the follow spring: same path at 30, 60 and 144 Hz, a lag of speed x smoothing time, no overshoot, floor plane only', () => {

	const times = [ 0.5, 1, 3 ];
	const runs = [ 30, 60, 144 ].map( ( hz ) => walkAt( hz, times ) );
	for ( const r of runs ) {

		// a root moving at 1 m/s is followed SMOOTH_TIME behind (the spring's steady lag), at any frame rate
		assert.ok( Math.abs( ( 1 - r.x[ 1 ] ) - SMOOTH_TIME ) < 0.05, `lag ${ 1 - r.x[ 1 ] } m at 1 m/s` );
		assert.ok( Math.abs( r.x[ 2 ] - 1 ) < 1e-3, `settled at ${ r.x[ 2 ] }` );
		assert.ok( r.overshoot < 1e-9, `overshoot ${ r.overshoot }` );
		// camera and target carried by the same step; height untouched
		assert.ok( Math.abs( r.cam.x - r.follow.x ) < 1e-9 && Math.abs( r.target.x - r.follow.x ) < 1e-9 );
		assert.equal( r.cam.y, 1.25 );
		assert.equal( r.target.y, 1 );
		assert.ok( Math.abs( r.cam.z + 0.9 ) < 1e-9 && Math.abs( r.target.z - 2.5 ) < 1e-9 );

	}

	for ( let k = 0; k < times.length; k ++ ) {

		const xs = runs.map( ( r ) => r.x[ k ] );
		assert.ok( Math.max( ...xs ) - Math.min( ...xs ) < 0.02, `at ${ times[ k ] } s: ${ xs }` );

	}

} );

test( 'the follow spring: world applied, height ignored, dropped frames held, at rest nothing moves', () => {

	const { follow, ref, setRoot } = onePoseFollow();
	setRoot( 0.2, 1, 2.5 );
	// world: a quarter turn about y and a floor translation (column-major)
	const world = Float64Array.of( 0, 0, - 1, 0, 0, 1, 0, 0, 1, 0, 0, 0, 3, 0, 4, 1 );
	assert.equal( follow.update( ref, world, 1 / 30, null, null ), false, 'the first update only places the spring' );
	assert.ok( Math.abs( follow.x - ( 2.5 + 3 ) ) < 1e-6 && Math.abs( follow.z - ( - 0.2 + 4 ) ) < 1e-6, `${ follow.x } ${ follow.z }` );
	const cam = { x: 0, y: 0, z: 0 };
	assert.equal( follow.update( ref, world, 1 / 30, cam, null ), false, 'at rest' );
	setRoot( 0.2, 1.6, 2.5 ); // a jump: only the height changes
	assert.equal( follow.update( ref, world, 1 / 30, cam, null ), false, 'height is not followed' );
	setRoot( 0, 0, 0 ); // a dropped frame: the goal stays
	assert.equal( follow.update( ref, world, 1 / 30, cam, null ), false );
	ref.block = - 1; // skeleton not arrived
	assert.equal( follow.update( ref, world, 1 / 30, cam, null ), false );
	ref.block = 0;
	setRoot( 1.2, 1, 2.5 ); // one metre along x in the motion = along -z in the world
	for ( let i = 0; i < 90; i ++ ) follow.update( ref, world, 1 / 30, cam, null );
	assert.ok( Math.abs( cam.x ) < 1e-3 && Math.abs( cam.z + 1 ) < 1e-3, JSON.stringify( cam ) );
	assert.equal( cam.y, 0 );

} );

// ---------------------------------------------------------------- the tablet viewer

/** Touch points through CDP (Playwright's tap is one finger only). */
async function touch( cdp, type, points ) {

	await cdp.send( 'Input.dispatchTouchEvent', { type, touchPoints: points.map( ( [ x, y ], id ) => ( { x, y, id } ) ) } );

}

test( 'viewer: the camera follows the figure over several metres, keeping it in view and keeping the user\'s orbit', { timeout: 240000 }, async ( t ) => {

	const context = await tabletContext( browser );
	try {

		const page = await context.newPage();
		const errors = [];
		page.on( 'pageerror', ( e ) => errors.push( e.message ) );
		await page.goto( `${ server.url }/v/${ TOKEN }` );
		await page.waitForFunction( () => globalThis.kinegraph && globalThis.kinegraph.state.phase === 'playing' && globalThis.kinegraph.state.loadedMs !== null, null, WAIT );
		// every drawn frame from here on: how far from the middle the figure's centre gets
		await page.evaluate( () => {

			const k = globalThis.kinegraph;
			const w = globalThis.__follow = { frames: 0, worst: 0, worstAt: null };
			const watch = () => {

				const s = k.figureOnScreen();
				const m = Math.max( Math.abs( s.ndc[ 0 ] ), Math.abs( s.ndc[ 1 ] ) );
				if ( m > w.worst ) {

					w.worst = m;
					w.worstAt = { ...s, frame: k.state.framesPlayed };

				}

				w.frames ++;
				requestAnimationFrame( watch );

			};
			requestAnimationFrame( watch );

		} );
		const look = () => page.evaluate( () => {

			const k = globalThis.kinegraph;
			const p = k.view.camera.position;
			const t = k.controls.target;
			return { ...k.figureOnScreen(), target: [ t.x, t.y, t.z ], offset: [ p.x - t.x, p.y - t.y, p.z - t.z ] };

		} );
		const first = await look();
		// placed as before the follow existed: in front of the figure, 3.4 m back, 0.25 m up; the follow keeps that offset
		assert.ok( Math.hypot( first.offset[ 0 ], first.offset[ 1 ] - 0.25, first.offset[ 2 ] + 3.4 ) < 1e-6, `offset ${ first.offset }` );

		const ids = made.motions;
		const cdp = await context.newCDPSession( page );
		let orbit = null;
		const seen = [];
		const taps = 9;
		for ( let i = 1; i <= taps; i ++ ) {

			const id = ids[ i % ids.length ];
			const before = await page.evaluate( () => globalThis.kinegraph.state.framesPlayed );
			await page.locator( `#motions button[data-motion="${ id }"]` ).tap();
			await page.waitForFunction( ( [ m, f ] ) => {

				const a = globalThis.kinegraph.state.lastArrival;
				return a && a.motion === m && a.framesPlayed > f;

			}, [ id, before ], WAIT );
			const s = await look();
			seen.push( s );
			assert.ok( Math.abs( s.ndc[ 0 ] ) < CENTRAL && Math.abs( s.ndc[ 1 ] ) < CENTRAL && s.ndc[ 2 ] < 1, `arrival ${ i } at ${ id }: figure at NDC ${ s.ndc } (centre ${ s.centre }, camera ${ s.camera })` );
			if ( orbit ) assert.ok( Math.hypot( s.offset[ 0 ] - orbit[ 0 ], s.offset[ 1 ] - orbit[ 1 ], s.offset[ 2 ] - orbit[ 2 ] ) < 1e-6, `the orbit was kept: offset ${ orbit } -> ${ s.offset }` );
			else assert.ok( Math.hypot( s.offset[ 0 ] - first.offset[ 0 ], s.offset[ 1 ] - first.offset[ 1 ], s.offset[ 2 ] - first.offset[ 2 ] ) < 1e-6, `offset ${ first.offset } -> ${ s.offset }` );

			if ( i === 3 ) {

				// the user orbits with one finger: the camera's angle changes, its distance does not
				await touch( cdp, 'touchStart', [ [ 400, 400 ] ] );
				for ( let k = 1; k <= 8; k ++ ) await touch( cdp, 'touchMove', [ [ 400 + 25 * k, 400 - 6 * k ] ] );
				await touch( cdp, 'touchEnd', [] );
				// a swipe starts a fling, and Chromium swallows the click of the tap that stops it: one
				// tap on the empty floor below the figure stops it, so the next button tap is a click
				await touch( cdp, 'touchStart', [ [ 60, 700 ] ] );
				await touch( cdp, 'touchEnd', [] );
				const o = await look();
				const az = ( v ) => Math.atan2( v[ 0 ], v[ 2 ] );
				assert.ok( Math.abs( az( o.offset ) - az( s.offset ) ) > 0.3, `orbit: azimuth ${ az( s.offset ) } -> ${ az( o.offset ) }` );
				assert.ok( Math.abs( Math.hypot( ...o.offset ) - Math.hypot( ...s.offset ) ) < 1e-6 );
				orbit = o.offset;

			}

		}

		await page.screenshot( { path: join( ART, 'follow-after-walk.png' ) } );
		const travelled = Math.hypot( seen[ taps - 1 ].centre[ 0 ] - first.centre[ 0 ], seen[ taps - 1 ].centre[ 2 ] - first.centre[ 2 ] );
		assert.ok( travelled > 5, `the figure travelled ${ travelled } m` );
		const carried = Math.hypot( seen[ taps - 1 ].target[ 0 ] - first.target[ 0 ], seen[ taps - 1 ].target[ 2 ] - first.target[ 2 ] );
		assert.ok( Math.abs( carried - travelled ) < 1.5, `the orbit target moved ${ carried } m with it` );
		assert.ok( Math.abs( seen[ taps - 1 ].target[ 1 ] - first.target[ 1 ] ) < 1e-9, 'the target keeps its height' );
		const w = await page.evaluate( () => globalThis.__follow );
		t.diagnostic( `travelled ${ travelled.toFixed( 2 ) } m; at arrivals |NDC| up to ${ Math.max( ...seen.map( ( s ) => Math.max( Math.abs( s.ndc[ 0 ] ), Math.abs( s.ndc[ 1 ] ) ) ) ).toFixed( 3 ) }, over ${ w.frames } drawn frames up to ${ w.worst.toFixed( 3 ) }` );
		assert.ok( w.frames > 100 && w.worst < CENTRAL, `over ${ w.frames } drawn frames the figure's centre reached NDC ${ w.worst }: ${ JSON.stringify( w.worstAt ) }` );

		// reset view: in front of the figure where it is now
		await page.locator( '#reset' ).tap();
		const r = await look();
		assert.ok( Math.hypot( r.offset[ 0 ], r.offset[ 1 ] - 0.25, r.offset[ 2 ] + 3.4 ) < 1e-6, `offset after reset ${ r.offset }` );
		assert.ok( Math.abs( r.ndc[ 0 ] ) < CENTRAL && Math.abs( r.ndc[ 1 ] ) < CENTRAL );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

// ---------------------------------------------------------------- the editor's animation preview

const TYPES = { '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8', '.json': 'application/json', '.bin': 'application/octet-stream' };

/**
 * A page holding only the editor's AnimationPreview, with the editor's own import map
 * (frontend/index.html) and files served as the kinegraph server serves them: / from frontend/,
 * /v/ from viewer/; /pkg/ is the walk package.
 */
async function previewPage( context ) {

	const importMap = readFileSync( join( REPO, 'frontend', 'index.html' ), 'utf8' ).match( /<script type="importmap">[\s\S]*?<\/script>/ )[ 0 ];
	const html = `<!doctype html><html><head><meta charset="utf-8">${ importMap }</head><body>
<canvas id="player-canvas" style="width: 640px; height: 480px; display: block"></canvas><nav id="player-motions"></nav><p id="player-status"></p>
<script type="module">
import { loadPackage } from 'kinegraph-player';
import { AnimationPreview } from '/src/animation-preview.js';
const listeners = [];
const editor = { signals: { packageLoaded: { add: ( f ) => listeners.push( f ) } } };
const $ = ( id ) => document.getElementById( id );
globalThis.preview = new AnimationPreview( editor, $( 'player-canvas' ), $( 'player-motions' ), $( 'player-status' ) );
const pkg = await loadPackage( '/pkg/manifest.json' );
for ( const f of listeners ) f( pkg );
</script></body></html>`;
	const page = await context.newPage();
	await page.route( 'http://editor.test/**', async ( route ) => {

		const path = decodeURIComponent( new URL( route.request().url() ).pathname );
		if ( path === '/preview.html' ) return route.fulfill( { status: 200, contentType: TYPES[ '.html' ], body: html } );
		const rel = normalize( path ).replace( /^\/+/, '' );
		const file = rel.startsWith( 'pkg/' ) ? join( dir, rel.slice( 4 ) ) : rel.startsWith( 'v/' ) ? join( REPO, 'viewer', rel.slice( 2 ) ) : join( REPO, 'frontend', rel );
		if ( rel.startsWith( '..' ) || ! existsSync( file ) ) return route.fulfill( { status: 404, body: 'not found' } );
		return route.fulfill( { status: 200, contentType: TYPES[ extname( file ) ] || 'application/octet-stream', body: readFileSync( file ) } );

	} );
	return page;

}

test( 'editor preview: the camera follows the figure over several metres and keeps it in view', { timeout: 240000 }, async ( t ) => {

	const context = await browser.newContext( { viewport: { width: 1000, height: 700 }, locale: 'en-US' } );
	try {

		const page = await previewPage( context );
		const errors = [];
		page.on( 'pageerror', ( e ) => errors.push( e.message ) );
		await page.goto( 'http://editor.test/preview.html' );
		await page.waitForFunction( () => globalThis.preview && globalThis.preview.aimed, null, WAIT );
		const look = () => page.evaluate( () => globalThis.preview.figureOnScreen() );
		const first = await look();
		const taps = 6;
		let last = null;
		let worst = 0;
		for ( let i = 1; i <= taps; i ++ ) {

			await page.click( `#player-motions button[data-index="${ i % 3 }"]` );
			await page.waitForFunction( ( m ) => {

				const p = globalThis.preview.player;
				return p.motion === m && ! p.pending && p.splice < 0;

			}, i % 3, WAIT );
			last = await look();
			worst = Math.max( worst, Math.abs( last.ndc[ 0 ] ), Math.abs( last.ndc[ 1 ] ) );
			assert.ok( Math.abs( last.ndc[ 0 ] ) < CENTRAL && Math.abs( last.ndc[ 1 ] ) < CENTRAL && last.ndc[ 2 ] < 1, `arrival ${ i }: figure at NDC ${ last.ndc } (centre ${ last.centre }, camera ${ last.camera })` );

		}

		const travelled = Math.hypot( last.centre[ 0 ] - first.centre[ 0 ], last.centre[ 2 ] - first.centre[ 2 ] );
		assert.ok( travelled > 3.5, `the figure travelled ${ travelled } m` );
		t.diagnostic( `travelled ${ travelled.toFixed( 2 ) } m; at arrivals |NDC| up to ${ worst.toFixed( 3 ) }` );
		await page.locator( '#player-canvas' ).screenshot( { path: join( ART, 'follow-editor-preview.png' ) } );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

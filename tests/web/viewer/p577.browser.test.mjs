// Acceptance on a real session: the nine Kinder-Gator exercises of person p577 uploaded to a real
// `kinegraph serve` (embedded default: SQLite, blob folder, in-process jobs) through the REST API,
// built with the default preset, published, and played in the tablet viewer in headless Chromium.
// Every button is enabled (every motion reaches every other); each motion is tapped in turn, from
// whatever is playing, and must arrive: the figure shows the target's first frame exactly
// `frameWaitFrames` player steps after the tap (the wait the viewer announced and counts down in
// its status), and the target's loop `waitFrames` steps after it.
//
// Measured in player steps, not milliseconds: the viewer steps the player from
// requestAnimationFrame by an accumulator (app.js tick: one step per 1/fps of elapsed time, at
// most four per animation frame, and a stalled tab drops the backlog), so on a busy machine the
// wall time of a wait drifts from frames / fps while the steps are exact. A tap is a click
// handler between two animation frames, so no step is half done when the request is planned;
// state.framesPlayed counts exactly the player's steps (checked against player.frameCount).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, readFileSync, readdirSync, writeFileSync } from 'node:fs';
import { basename, join, resolve } from 'node:path';
import { REPO } from './fixture.mjs';
import { startServe } from './kinegraph-server.mjs';
import { launch, tabletContext } from './browser.mjs';
import { modelFromManifest } from '../../../viewer/src/player.js';

const KINDERGATOR = resolve( REPO, '../shared/datasets/kinect_v1/kindergator' );
// the exercises of tests/backend/motion/graph/test_real_graphs.py (KG), in that order
const EXERCISES = [ '06', '10', '12', '13', '14', '15', '17', '19', '23' ];
const ART = join( REPO, 'artifacts', 'viewer' );
const BUILD_DEADLINE_MS = 180000; // polled: a build of nine takes seconds, a busy 2-core machine more
const WAIT = { timeout: 30000 }; // conditions, never sleeps: the longest wait here is about 10 s of playing

const missing = ! existsSync( KINDERGATOR );
if ( missing && process.env.CI === 'true' ) throw new Error( `real recordings ${ KINDERGATOR } are missing (expected ../shared/datasets beside the checkout)` );

let server, browser, share, graph;

const api = ( method, path, body ) => server.api( method, path, body );

before( async () => {

	if ( missing ) return;
	mkdirSync( ART, { recursive: true } );
	const names = readdirSync( KINDERGATOR );
	const files = EXERCISES.map( ( k ) => {

		const f = names.filter( ( n ) => n.startsWith( `POSE-p577_${ k }-` ) && n.endsWith( '.csv' ) );
		assert.equal( f.length, 1, `one recording of p577 exercise ${ k } in ${ KINDERGATOR }` );
		return join( KINDERGATOR, f[ 0 ] );

	} );
	server = await startServe();
	browser = await launch();
	const ids = [];
	for ( const file of files ) {

		const form = new FormData();
		form.append( 'file', new Blob( [ readFileSync( file ) ] ), basename( file ) );
		const made = await api( 'POST', '/motions?synthetic_body=false', form ); // the graph on the recorded skeletons alone
		assert.equal( made.length, 1, basename( file ) );
		ids.push( made[ 0 ].id );

	}

	const anim = await api( 'POST', '/animations', { name: 'p577', motion_ids: ids, preset: 'default' } );
	const job = await api( 'POST', `/animations/${ anim.id }/build` );
	const deadline = Date.now() + BUILD_DEADLINE_MS;
	for ( ;; ) {

		const j = await api( 'GET', `/jobs/${ job.id }` );
		if ( j.status === 'succeeded' ) break;
		if ( [ 'failed', 'cancelled' ].includes( j.status ) ) throw new Error( `build ${ j.status }: ${ j.error }\n${ server.log() }` );
		if ( Date.now() > deadline ) throw new Error( `build not done within ${ BUILD_DEADLINE_MS / 1000 } s: ${ JSON.stringify( j ) }` );
		await new Promise( ( r ) => setTimeout( r, 250 ) ); // the next poll, not a wait for a result

	}

	graph = await api( 'GET', `/animations/${ anim.id }/graph` );
	share = await api( 'POST', '/shares', { animation_id: anim.id } );

} );

after( async () => {

	if ( browser ) await browser.close();
	if ( server ) await server.close();

} );

test( 'p577: every button is enabled, and each tap arrives after exactly the announced wait', { skip: missing && 'Kinder-Gator recordings missing', timeout: 240000 }, async () => {

	assert.equal( graph.motions.length, 9 );
	assert.equal( graph.health.reachability, 1, `every motion reaches every other: ${ graph.health.warnings.join( '; ' ) }` );
	const context = await tabletContext( browser );
	try {

		const page = await context.newPage();
		const errors = [];
		page.on( 'pageerror', ( e ) => errors.push( e.message ) );
		await page.goto( share.url + '?attract=0' ); // the visitor taps; no attract tour however long the build and loading take
		// the whole package is in and the figure plays
		await page.waitForFunction( () => {

			const s = globalThis.kinegraph && globalThis.kinegraph.state;
			return s && s.phase === 'playing' && s.loadedMs !== null && s.blocks > 0 && s.blocksLoaded === s.blocks && s.framesPlayed > 5;

		}, null, WAIT );
		const manifest = await page.evaluate( () => globalThis.kinegraph.player.manifest );
		const md = modelFromManifest( manifest );
		const ids = manifest.motions.map( ( m ) => m.id );
		const fps = manifest.fps;
		assert.deepEqual( ids, graph.motions.map( ( m ) => m.id ) );

		// every button is enabled; each one the player can reach from here
		const buttons = async () => page.evaluate( () => [ ...document.querySelectorAll( '#motions button' ) ].map( ( b ) => ( { id: b.dataset.motion, disabled: b.disabled, name: b.textContent } ) ) );
		const shown = await buttons();
		assert.equal( shown.length, 9 );
		assert.deepEqual( shown.filter( ( b ) => b.disabled ), [], 'no button is disabled' );
		assert.ok( await page.evaluate( ( n ) => Array.from( { length: n }, ( _, i ) => globalThis.kinegraph.player.canReach( i ) ).every( Boolean ), ids.length ) );
		const names = Object.fromEntries( shown.map( ( b ) => [ b.id, b.name ] ) );

		// record every step the player shows (step count, motion, captured frame, edge, spliced frame)
		await page.evaluate( () => {

			const p = globalThis.kinegraph.player;
			const rec = globalThis.__rec = { steps: [], request: null };
			const step = p.step.bind( p );
			const request = p.request.bind( p );
			p.step = () => {

				step();
				if ( rec.request ) rec.steps.push( [ p.frameCount, p.motion, p.frame, p.currentEdge, p.spliceFrame, performance.now() ] );
				return p;

			};
			p.request = ( id ) => {

				const r = request( id );
				rec.request = { at: p.frameCount, ms: performance.now(), heading: p.heading, ...r };
				rec.steps = [];
				return r;

			};

		} );

		const rows = [];
		const left = new Set( ids );
		for ( let attempt = 0; left.size && attempt < 3 * ids.length; attempt ++ ) {

			// the next motion: one not tapped yet that is not playing and that the player is not
			// heading home to by itself (a motion without a loop plays through, then heads home)
			const { heading, home } = await page.evaluate( () => ( { heading: globalThis.kinegraph.player.heading, home: globalThis.kinegraph.player.home } ) );
			const pick = [ ...left ].find( ( id ) => ids.indexOf( id ) !== heading && ids.indexOf( id ) !== home ) || [ ...left ].find( ( id ) => ids.indexOf( id ) !== heading ) || [ ...left ][ 0 ];
			const b = ids.indexOf( pick );
			assert.deepEqual( ( await buttons() ).filter( ( x ) => x.disabled ), [], `no button is disabled before the tap for ${ pick }` );
			await page.locator( `#motions button[data-motion="${ pick }"]` ).tap();
			const at = await page.evaluate( () => {

				const k = globalThis.kinegraph;
				return { req: k.state.lastRequest, rec: globalThis.__rec.request, status: document.getElementById( 'status' ).textContent };

			} );
			const { req } = at;
			assert.equal( req.motion, pick );
			if ( req.transitions.length === 0 && req.waitFrames === 0 ) continue; // it had just become the motion playing: nothing to wait for; tap another first
			assert.ok( req.ok && req.frameWaitFrames >= 1 && req.waitFrames >= req.frameWaitFrames && req.firstFrames >= 1 && req.firstFrames <= req.frameWaitFrames, JSON.stringify( req ) );
			assert.equal( req.framesPlayed, at.rec.at, 'the viewer counts exactly the player\'s steps' );
			assert.equal( req.route[ 0 ], ids[ at.rec.heading ] );
			assert.equal( req.route[ req.route.length - 1 ], pick );
			// the route names the motions passed: a skip on the way (a jump within one motion) adds none
			assert.equal( req.route.length, req.transitions.filter( ( k ) => ! md.isSkip( k ) ).length + 1 );
			assert.deepEqual( req.transitions, at.rec.transitions );
			assert.equal( req.frameWaitSeconds, req.frameWaitFrames / fps );

			// the status announces the wait until the figure starts the target and counts it down:
			// its figure, plus the steps played since the tap, is the announced wait
			const countdown = async () => {

				const s = await page.evaluate( () => ( { status: document.getElementById( 'status' ).textContent, switchIn: globalThis.kinegraph.state.switchIn, pending: globalThis.kinegraph.player.pending } ) );
				if ( ! s.pending ) return null;
				assert.ok( s.switchIn, JSON.stringify( s ) );
				assert.equal( s.switchIn.frames + s.switchIn.framesPlayed - req.framesPlayed, req.frameWaitFrames, `countdown for ${ pick }: ${ JSON.stringify( s ) }` );
				const secs = s.switchIn.frames / fps;
				assert.equal( s.status, secs > 0.05 ? `Switching to “${ names[ pick ] }” in ${ secs.toFixed( 1 ) } s` : `Switching to “${ names[ pick ] }”…` );
				return s.switchIn;

			};
			const first = await countdown();
			let later = null;
			if ( req.frameWaitFrames >= 20 ) {

				// half-way through the wait the status shows less (it is refreshed every 200 ms)
				await page.waitForFunction( ( [ f0, half ] ) => {

					const s = globalThis.kinegraph.state;
					return ! globalThis.kinegraph.player.pending || ( s.switchIn && s.switchIn.framesPlayed >= f0 + half );

				}, [ req.framesPlayed, req.frameWaitFrames >> 1 ], WAIT );
				later = await countdown();
				if ( first && later ) assert.ok( later.frames < first.frames, `counting down: ${ first.frames } then ${ later.frames }` );

			}

			// it arrives (the request is fulfilled at the end of the route's last transition) ...
			await page.waitForFunction( ( m ) => {

				const a = globalThis.kinegraph.state.lastArrival;
				return a && a.motion === m && globalThis.kinegraph.state.pending === null;

			}, pick, WAIT );
			// ... and plays on until its loop (its first frame without a loop) has been reached
			await page.waitForFunction( ( w ) => {

				const r = globalThis.__rec;
				return r.steps.length && r.steps[ r.steps.length - 1 ][ 0 ] - r.request.at >= w;

			}, req.waitFrames, WAIT );
			const rec = await page.evaluate( () => globalThis.__rec );
			const L = md.loopEdge( b );
			let frameAt = - 1, loopAt = - 1, frameStep = null;
			for ( const s of rec.steps ) {

				const [ count, motion, frame, edge, k ] = s;
				// the captured frame of `motion` shown, or the one a spliced frame stands in for (from the n-th on)
				const f = frame >= 0 ? frame : ( edge >= 0 && k >= md.edgeHalfWidth[ edge ] ? md.edgeTo[ edge ] + k - md.edgeHalfWidth[ edge ] : - 1 );
				if ( motion !== b || f < 0 ) continue;
				if ( frameAt < 0 ) {

					frameAt = count - rec.request.at;
					frameStep = s;

				}

				if ( loopAt < 0 && ( L < 0 || ( f >= md.edgeTo[ L ] && f <= md.edgeFrom[ L ] ) ) ) loopAt = count - rec.request.at;

			}

			// the first frame of the target is shown by the route's last transition (its n-th spliced frame)
			const last = req.transitions[ req.transitions.length - 1 ];
			assert.equal( frameStep[ 3 ], last, `${ pick }: first shown by the route's last transition` );
			const row = {
				from: req.route[ 0 ], to: pick, route: req.route.join( ' → ' ), bridges: req.transitions.filter( ( k ) => manifest.transitions[ k ].synthesized ).length,
				announced_frames: req.frameWaitFrames, measured_frames: frameAt,
				announced_loop_frames: req.waitFrames, measured_loop_frames: loopAt,
				announced_s: +( req.frameWaitFrames / fps ).toFixed( 3 ), wall_s: +( ( frameStep[ 5 ] - rec.request.ms ) / 1000 ).toFixed( 3 ),
				status: at.status,
			};
			rows.push( row );
			assert.equal( frameAt, req.frameWaitFrames, `${ req.route[ 0 ] } -> ${ pick }: first frame of the target ${ frameAt } steps after the tap, announced ${ req.frameWaitFrames }` );
			assert.equal( loopAt, req.waitFrames, `${ req.route[ 0 ] } -> ${ pick }: its loop ${ loopAt } steps after the tap, announced ${ req.waitFrames }` );
			left.delete( pick );

		}

		assert.deepEqual( [ ...left ], [], 'every motion was tapped and arrived' );
		console.log( 'p577 waits (player steps at %d fps; wall time for reference only):', fps );
		console.table( rows.map( ( r ) => ( { route: r.route, bridges: r.bridges, announced: r.announced_frames, measured: r.measured_frames, loop_announced: r.announced_loop_frames, loop_measured: r.measured_loop_frames, announced_s: r.announced_s, wall_s: r.wall_s } ) ) );
		writeFileSync( join( ART, 'p577-waits.json' ), JSON.stringify( { quality: { latency_median_s: graph.quality.latency_median_s, latency_worst_s: graph.quality.latency_worst_s, loop_latency_median_s: graph.quality.loop_latency_median_s, loop_latency_worst_s: graph.quality.loop_latency_worst_s, bridges: graph.health.bridges.length, transitions: graph.transitions.length }, taps: rows }, null, 1 ) );
		await page.screenshot( { path: join( ART, 'p577-tablet.png' ) } );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

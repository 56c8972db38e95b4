// Viewer benchmark: `node tests/web/viewer/bench.mjs [--quick] [--trace=FILE]` (from the repository root or anywhere).
//
// Builds paper-4 (4 motions x 900 frames x 20,000 points) with the real pipeline, encodes its
// viewer package, serves it on 127.0.0.1 and opens the share link in headless Chromium on a
// tablet viewport with the network throttled to 50 Mbit/s (CDP Network.emulateNetworkConditions).
// Prints one line:
//   viewer: first_frame_s=... playing_s=... frame_script_ms=... frame_script_p50_ms=... ... package_mb=...
// first_frame_s: navigation start to the first drawn frame (target <= 2 s); frame_script_*:
// mean, p50/p95/p99 and max script time of a played frame (player step + draw calls; target
// <= 4 ms) at the package's points per frame, from playback start (blocks still arriving) through
// switches every 0.7 s until 6 switches after the last block; frames_over_4ms: how many exceeded
// 4 ms; step_*: its part in the player's step and showFrame (pure script: choosing and copying the
// frame's points); render_*: its part in renderer.render (three.js plus WebGL calls, which block
// when the GPU process falls behind: here a software GPU on a shared CPU); reference_copy_*: a
// fixed 120 kB copy timed every 20 ms on the page's thread during the same frames (this machine's
// own stalls: a frame's max near this max is the machine, not the viewer); block_arrival_max_ms: longest viewer-side handling of an arrived block (outside frames);
// frame_gap_*: time between animation frames (any main-thread hitch, e.g. decoding a block, shows
// here); late_frames: gaps over 1.5 capture frame periods; package_mb: the package's size (target <= 25 MB).
import { execFileSync } from 'node:child_process';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { PYTHON, HERE } from './fixture.mjs';
import { startServer } from './server.mjs';
import { launch, throttledTablet } from './browser.mjs';

const quick = process.argv.includes( '--quick' );
// --trace=FILE: also record a Chrome trace (CDP Tracing, timeline + V8 GC) of the measured frames,
// to see what a slow frame spends its time on (open it in chrome://tracing or Perfetto)
const traceArg = process.argv.find( ( a ) => a.startsWith( '--trace=' ) );
const tracePath = traceArg ? traceArg.slice( 8 ) : null;
const dir = mkdtempSync( join( tmpdir(), 'kg-bench-' ) );
let server;
let browser;
try {

	const made = JSON.parse( execFileSync( PYTHON, [ join( HERE, 'make_paper4.py' ), dir, ...( quick ? [ '--quick' ] : [] ) ], { encoding: 'utf8', stdio: [ 'ignore', 'pipe', 'inherit' ] } ).trim().split( '\n' ).pop() );
	const token = 'tok_bench_0123456789abcdef';
	server = await startServer( { [ token ]: { dir, name: 'paper-4', motions: made.motions.map( ( id ) => ( { id, name: id } ) ) } } );
	browser = await launch();
	const { context, page, cdp } = await throttledTablet( browser, `${ server.url }/v/${ token }` );
	const first = await page.evaluate( () => ( { first: globalThis.kinegraph.state.firstFrameMs, playing: globalThis.kinegraph.state.playingMs } ) );
	// per-frame figures from playback start: blocks still arriving (decode, GPU setup) and
	// transitions (switches every 0.7 s) are inside the measured frames, then 6 more switches
	// once everything has arrived
	await page.evaluate( () => globalThis.kinegraph.resetStats() );
	// reference measured beside the frames: the same fixed work (copying one frame's 120 kB into
	// preallocated arrays) every 20 ms on the same thread; its max shows how long this shared
	// machine stalls the page by itself (preemption, GC), whatever the viewer does
	await page.evaluate( () => {

		const src = new Uint8Array( 120000 ).fill( 7 );
		const dst = new Uint8Array( 120000 );
		const ref = globalThis.__kgReference = { samples: [], max: 0 };
		ref.timer = setInterval( () => {

			const t = performance.now();
			dst.set( src );
			const ms = performance.now() - t;
			ref.samples.push( ms );
			if ( ms > ref.max ) ref.max = ms;

		}, 20 );

	} );
	const trace = [];
	if ( tracePath ) {

		cdp.on( 'Tracing.dataCollected', ( e ) => trace.push( ...e.value ) );
		await cdp.send( 'Tracing.start', { categories: 'devtools.timeline,v8,disabled-by-default-v8.gc,blink.user_timing,gpu', transferMode: 'ReportEvents' } );

	}

	const ids = made.motions;
	let k = 0;
	const request = async () => {

		await page.evaluate( ( id ) => globalThis.kinegraph.request( id ), ids[ ( k + 1 ) % ids.length ] );
		k ++;
		await page.waitForTimeout( 700 );

	};

	while ( ! await page.evaluate( () => globalThis.kinegraph.state.loadedMs !== null ) ) await request();
	const during = k;
	for ( let j = 0; j < 6; j ++ ) await request();
	const st = await page.evaluate( () => globalThis.kinegraph.frameStats() );
	const s = st.script;
	const ref = await page.evaluate( () => {

		const r = globalThis.__kgReference;
		clearInterval( r.timer );
		const v = r.samples.sort( ( a, b ) => a - b );
		return { n: v.length, p99: v[ Math.ceil( 0.99 * v.length ) - 1 ], max: r.max };

	} );
	if ( tracePath ) {

		const done = new Promise( ( r ) => cdp.once( 'Tracing.tracingComplete', r ) );
		await cdp.send( 'Tracing.end' );
		await done;
		writeFileSync( tracePath, JSON.stringify( trace ) );

	}

	const fig = {
		first_frame_s: ( first.first / 1000 ).toFixed( 3 ),
		playing_s: ( first.playing / 1000 ).toFixed( 3 ),
		frame_script_ms: s.mean.toFixed( 3 ),
		frame_script_p50_ms: s.p50.toFixed( 3 ),
		frame_script_p95_ms: s.p95.toFixed( 3 ),
		frame_script_p99_ms: s.p99.toFixed( 3 ),
		frame_script_max_ms: s.max.toFixed( 2 ),
		frames_over_4ms: s.over,
		frames_measured: s.count,
		switches: `${ k } (${ during } while loading)`,
		step_p99_ms: st.step.p99.toFixed( 3 ),
		step_max_ms: st.step.max.toFixed( 2 ),
		render_p99_ms: st.render.p99.toFixed( 3 ),
		render_max_ms: st.render.max.toFixed( 2 ),
		reference_copy_p99_ms: ref.p99.toFixed( 3 ),
		reference_copy_max_ms: ref.max.toFixed( 2 ),
		block_arrival_max_ms: st.arrival.max.toFixed( 2 ),
		frame_gap_p99_ms: st.gap.p99.toFixed( 1 ),
		frame_gap_max_ms: st.gap.max.toFixed( 1 ),
		late_frames: st.gap.over,
		package_mb: ( made.package_bytes / 1e6 ).toFixed( 2 ),
		points_per_frame: made.points_per_frame,
		frames_stored: `${ made.frames_stored }/${ made.frames_captured }`,
		max_quant_error_mm: made.max_error_mm,
		rms_quant_error_mm: made.rms_error_mm,
		kinect_depth_step_mm: made.kinect_depth_step_mm,
		build_s: made.build_s,
		encode_s: made.encode_s,
		workload: JSON.stringify( made.workload ),
	};
	console.log( 'viewer: ' + Object.entries( fig ).map( ( [ k, v ] ) => `${ k }=${ v }` ).join( ' ' ) );
	await context.close();

} finally {

	if ( browser ) await browser.close();
	if ( server ) await server.close();
	rmSync( dir, { recursive: true, force: true } );

}

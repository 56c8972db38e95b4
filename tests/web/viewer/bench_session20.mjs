// Viewer benchmark on session-20 (issue 16): `node tests/web/viewer/bench_session20.mjs [--quick] [--minutes=2] [--package=DIR]`.
//
// Builds session-20 (20 motions x 1,800 frames x 20,000 points; make_session20.py keeps its
// package in the workload cache), serves the package on 127.0.0.1 and opens the share in headless
// Chromium on a tablet viewport with the network throttled to 50 Mbit/s (as bench.mjs). Then a
// scripted visitor taps a random motion the player says it can reach (not the one playing) every
// 3 s for 2 minutes. `--package=DIR` serves a package folder made before (make_session20.py DIR)
// instead, so that two viewers are measured on the very same package. Prints one line:
//   viewer-session20: first_frame_s=... peak_package_mb=... budget_mb=... taps=... arrived=...
//   late_over_1s=... worst_late_s=... worst_late_frames=... loading_taps=... evictions=... package_mb=...
// first_frame_s: navigation start to the first drawn frame (target <= 2 s). peak_package_mb: the
// most memory the package's resident blocks held (block bytes and decoded arrays; target <= 300 MB).
// For every tap, the announced switch time is what the viewer says at the tap (the plan's wait
// to the target's first frame; when the route's blocks are still loading, its forecast including
// the wait for them, switch-forecast.js; 0 when it foresaw nothing, so all of such a wait counts
// as late); loading_taps: taps whose route was still loading, unforeseen_taps: of those, the ones
// without a forecast; late = when the target's first frame shows minus tap
// time minus the announcement, in wall seconds (late_*_s) and in player steps (late_*_frames, the
// player's own clock: a frame the machine draws late counts in seconds, not in steps); a tap that
// the next one replaces before its target shows counts as late by the time it waited beyond its
// announcement. Target: never more than 1 s late.
import { execFileSync } from 'node:child_process';
import { mkdtempSync, rmSync, readFileSync, readdirSync, statSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { PYTHON, HERE } from './fixture.mjs';
import { startServer } from './server.mjs';
import { launch, throttledTablet } from './browser.mjs';

const quick = process.argv.includes( '--quick' );
const minArg = process.argv.find( ( a ) => a.startsWith( '--minutes=' ) );
const minutes = minArg ? Number( minArg.slice( 10 ) ) : ( quick ? 0.5 : 2 );
const pkgArg = process.argv.find( ( a ) => a.startsWith( '--package=' ) );
const dir = pkgArg ? pkgArg.slice( 10 ) : mkdtempSync( join( tmpdir(), 'kg-bench20-' ) );
let server;
let browser;
try {

	const made = pkgArg ? {
		workload: 'session-20 (given package)',
		motions: JSON.parse( readFileSync( join( dir, 'manifest.json' ), 'utf8' ) ).motions.map( ( m ) => m.id ),
		package_bytes: readdirSync( dir ).reduce( ( s, f ) => s + statSync( join( dir, f ) ).size, 0 ),
		build_s: 0,
	} : JSON.parse( execFileSync( PYTHON, [ join( HERE, 'make_session20.py' ), dir, ...( quick ? [ '--quick' ] : [] ) ], { encoding: 'utf8', stdio: [ 'ignore', 'pipe', 'inherit' ], maxBuffer: 1 << 26 } ).trim().split( '\n' ).pop() );
	const token = 'tok_bench20_0123456789abcdef';
	server = await startServer( { [ token ]: { dir, name: 'session-20', motions: made.motions.map( ( id ) => ( { id, name: id } ) ) } } );
	browser = await launch();
	const { context, page } = await throttledTablet( browser, `${ server.url }/v/${ token }?attract=0`, 120000 );
	const first = await page.evaluate( () => globalThis.kinegraph.state.firstFrameMs );
	// the visitor, in the page: each animation frame notes when a tap's target shows its first frame
	await page.evaluate( () => {

		const k = globalThis.kinegraph;
		const v = globalThis.__visitor = { taps: [] };
		const watch = () => {

			const t = v.taps[ v.taps.length - 1 ];
			const p = k.player;
			if ( t && t.plannedMs === null && p.planned >= 0 ) t.plannedMs = performance.now();
			if ( t && t.shownMs === null && p.motion === t.target && p.frame >= 0 ) {

				t.shownMs = performance.now();
				t.shownFrames = k.state.framesPlayed;

			}

			requestAnimationFrame( watch );

		};

		requestAnimationFrame( watch );
		v.tap = ( seed ) => {

			const p = k.player;
			const M = p.manifest.motions.length;
			const can = [];
			for ( let i = 0; i < M; i ++ ) if ( i !== p.heading && p.canReach( i ) ) can.push( i );
			if ( ! can.length ) return null;
			const target = can[ Math.floor( seed * can.length ) ];
			const now = performance.now();
			const prev = v.taps[ v.taps.length - 1 ];
			if ( prev && prev.shownMs === null ) prev.replacedMs = now;
			k.request( p.manifest.motions[ target ].id );
			const r = k.state.lastRequest;
			v.taps.push( { target, tapMs: now, tapFrames: k.state.framesPlayed, ok: r.ok, loading: r.loading, announcedS: Math.max( 0, r.frameWaitSeconds ),
				announcedFrames: Math.max( 0, r.frameWaitFrames ), blockS: r.blockWaitSeconds, plannedMs: r.ok ? now : null, shownMs: null, shownFrames: null, replacedMs: null } );
			return target;

		};

	} );
	let seed = 12345;
	const rand = () => ( ( seed = ( seed * 1103515245 + 12345 ) % 2147483648 ) / 2147483648 );
	const end = Date.now() + minutes * 60000;
	while ( Date.now() < end ) {

		await page.evaluate( ( s ) => globalThis.__visitor.tap( s ), rand() );
		await page.waitForTimeout( 3000 );

	}

	// the last tap: wait for it (at most its announcement plus 10 s)
	await page.waitForFunction( () => {

		const t = globalThis.__visitor.taps.at( - 1 );
		return ! t || t.shownMs !== null || performance.now() > t.tapMs + 1000 * t.announcedS + 10000;

	}, null, { timeout: 60000 } );
	const res = await page.evaluate( () => {

		const k = globalThis.kinegraph;
		const fps = k.player.fps;
		let worstS = 0;
		let worstF = 0;
		let over = 0;
		let arrived = 0;
		let loading = 0;
		let unforeseen = 0;
		const lates = []; // the taps more than 0.5 s late, printed to stderr
		for ( const t of globalThis.__visitor.taps ) {

			if ( t.loading ) loading ++;
			if ( t.loading && t.announcedFrames === 0 ) unforeseen ++;
			let lateS;
			let lateF = 0;
			if ( t.shownMs !== null ) {

				arrived ++;
				lateS = ( t.shownMs - t.tapMs ) / 1000 - t.announcedS;
				lateF = t.shownFrames - t.tapFrames - t.announcedFrames;

			} else {

				const until = t.replacedMs !== null ? t.replacedMs : performance.now();
				lateS = Math.max( 0, ( until - t.tapMs ) / 1000 - t.announcedS );

			}

			if ( lateS > 1 ) over ++;
			if ( lateS > 0.5 ) lates.push( { tap: ( t.tapMs / 1000 ).toFixed( 1 ), loading: t.loading, announced_s: t.announcedS.toFixed( 2 ), blocks_s: t.blockS.toFixed( 2 ),
				planned_after_s: t.plannedMs === null ? null : ( ( t.plannedMs - t.tapMs ) / 1000 ).toFixed( 2 ), late_s: lateS.toFixed( 2 ) } );
			worstS = Math.max( worstS, lateS );
			worstF = Math.max( worstF, lateF );

		}

		return { lates, taps: globalThis.__visitor.taps.length, arrived, over, worstS, worstF: worstF / fps, loading, unforeseen,
			peak: k.state.peakResidentBytes, now: k.state.residentBytes, budget: k.state.budgetBytes, evictions: k.state.evictions,
			blocksLoaded: k.state.blocksLoaded, blocks: k.player.manifest.blocks.length };

	} );
	const fig = {
		first_frame_s: ( first / 1000 ).toFixed( 3 ),
		first_frame_target_s: 2,
		peak_package_mb: ( res.peak / 1e6 ).toFixed( 1 ),
		budget_mb: ( res.budget / 1e6 ).toFixed( 0 ),
		package_mb: ( made.package_bytes / 1e6 ).toFixed( 1 ),
		resident_blocks_end: `${ res.blocksLoaded }/${ res.blocks }`,
		evictions: res.evictions,
		taps: res.taps,
		arrived: res.arrived,
		loading_taps: res.loading,
		unforeseen_taps: res.unforeseen,
		late_over_1s: res.over,
		worst_late_s: res.worstS.toFixed( 2 ),
		worst_late_frames_s: res.worstF.toFixed( 2 ),
		late_target_s: 1,
		minutes,
		build_s: made.build_s,
		workload: JSON.stringify( made.workload ),
	};
	console.error( 'taps more than 0.5 s late:', JSON.stringify( res.lates ) );
	console.log( 'viewer-session20: ' + Object.entries( fig ).map( ( [ k, v ] ) => `${ k }=${ v }` ).join( ' ' ) );
	await context.close();

} finally {

	if ( browser ) await browser.close();
	if ( server ) await server.close();
	if ( ! pkgArg ) rmSync( dir, { recursive: true, force: true } );

}

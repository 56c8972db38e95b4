// Bridges and both switch latencies in the editor, in real headless Chromium against a real
// `kinegraph serve`: two synthetic motions built with a transition threshold no pair of their
// frames meets (transitions.max_cost_per_joint = 0.001 m), so the builder joins them with bridges
// (graph.json transitions with `synthesized: true`, `bridge: "join"`; backend bridges.py). The
// graph view draws them dashed in their own colour with a legend, the transition list and the
// inspector label them with cost per joint and blend, the quality box counts them and shows both
// latencies, the health box lists them; in English and in Japanese.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, readFileSync, readdirSync, rmSync } from 'node:fs';
import { join } from 'node:path';
import { ART, demoMotionFiles, launch, signIn, startServer, stopServer } from './serve.mjs';

const JOIN_RGB = [ 0xff, 0x5f, 0xa2 ]; // COLOURS.join of graph-view.js

let server, browser, files, graph, animation;

const api = ( method, path, body ) => server.api( method, path, body );

before( async () => {

	mkdirSync( ART, { recursive: true } );
	files = demoMotionFiles( 2 ); // two synthetic demo motions, skeletons only
	server = await startServer( { KINEGRAPH_SYNTHETIC_BODY_DEFAULT: 'false' } ); // skeleton-only takes stay so here (bodies: body.browser.test.mjs)
	browser = await launch();
	// upload, create and build through the REST API (the upload form is tested elsewhere)
	const ids = [];
	for ( const name of readdirSync( files ).sort() ) {

		const form = new FormData();
		form.append( 'file', new Blob( [ readFileSync( join( files, name ) ) ] ), name );
		ids.push( ( await api( 'POST', '/motions', form ) )[ 0 ].id );

	}

	animation = await api( 'POST', '/animations', { name: 'Bridged', motion_ids: ids, preset: 'default', overrides: { 'transitions.max_cost_per_joint': 0.001 } } );
	const job = await api( 'POST', `/animations/${ animation.id }/build` );
	const deadline = Date.now() + 120000; // generous for a busy 2-core machine; polled, not slept
	for ( ;; ) {

		const j = await api( 'GET', `/jobs/${ job.id }` );
		if ( j.status === 'succeeded' ) break;
		if ( [ 'failed', 'cancelled' ].includes( j.status ) ) throw new Error( `build ${ j.status }: ${ j.error }` );
		if ( Date.now() > deadline ) throw new Error( `build not done within 120 s: ${ JSON.stringify( j ) }` );
		await new Promise( ( r ) => setTimeout( r, 250 ) );

	}

	graph = await api( 'GET', `/animations/${ animation.id }/graph` );

} );

after( async () => {

	if ( browser ) await browser.close();
	await stopServer( server );
	if ( files ) rmSync( files, { recursive: true, force: true } );

} );

/** Sign in, open the animation; resolves once the inspect tab shows its graph. */
async function openInspect( locale ) {

	const context = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale } );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	await signIn( page, server );
	await page.click( '[data-tab=animations]' );
	await page.locator( '#animation-list li', { hasText: 'Bridged' } ).locator( 'button.open' ).click();
	await page.waitForSelector( 'body[data-tab=inspect]' );
	await page.waitForSelector( '#graph-view[data-bridges]' );
	return { context, page, errors };

}

const f2 = ( x ) => x.toFixed( 2 );
const f3 = ( x ) => x.toFixed( 3 );

test( 'bridges are drawn, listed, inspected and counted; both latencies are shown', { timeout: 120000 }, async () => {

	// the graph this test is about: every transition is a join bridge, blended over 2n frames
	const bridges = graph.transitions.map( ( e, k ) => [ e, k ] ).filter( ( [ e ] ) => e.synthesized );
	assert.ok( bridges.length >= 2, `the two motions are joined both ways by bridges: ${ JSON.stringify( graph.transitions ) }` );
	assert.ok( bridges.every( ( [ e ] ) => e.bridge === 'join' && e.n > graph.splices.n && e.leaves && e.lands ), JSON.stringify( bridges ) );
	assert.deepEqual( graph.health.bridges, bridges.map( ( [ , k ] ) => k ) );
	const q = graph.quality;
	assert.equal( typeof q.latency_median_s, 'number' );
	assert.equal( typeof q.loop_latency_median_s, 'number' );

	const { context, page, errors } = await openInspect( 'en-US' );
	try {

		// graph view: bridge edges of their own class and colour, and a legend that names them
		assert.equal( await page.getAttribute( '#graph-view', 'data-bridges' ), String( bridges.length ) );
		const drawn = await page.evaluate( () => globalThis.kinegraphEditor.graphView.cy.edges( '.bridge.join' ).map( ( e ) => [ e.data( 'index' ), e.style( 'line-style' ) ] ) );
		assert.deepEqual( drawn.map( ( [ i ] ) => i ).sort(), bridges.map( ( [ , k ] ) => k ).sort() );
		assert.ok( drawn.every( ( [ , style ] ) => style === 'dashed' ), JSON.stringify( drawn ) );
		assert.match( await page.textContent( '.graph-legend li[data-kind=join]' ), /bridge: joins motions that could not reach one another/ );
		assert.equal( await page.locator( '.graph-legend li[data-kind=shortcut]' ).count(), 0, 'no shortcut in this graph, none in the legend' );
		// pixels of the join colour on cytoscape's canvases, once it has drawn (counted in the page)
		await page.evaluate( () => {

			globalThis.kinegraphEditor.graphView.cy.fit( undefined, 20 );

		} );
		const pink = await page.waitForFunction( ( rgb ) => {

			let n = 0;
			for ( const c of document.querySelectorAll( '#graph-view canvas' ) ) {

				if ( ! c.width || ! c.height ) continue;
				const d = c.getContext( '2d' ).getImageData( 0, 0, c.width, c.height ).data;
				for ( let i = 0; i < d.length; i += 4 ) if ( d[ i + 3 ] > 200 && Math.abs( d[ i ] - rgb[ 0 ] ) + Math.abs( d[ i + 1 ] - rgb[ 1 ] ) + Math.abs( d[ i + 2 ] - rgb[ 2 ] ) < 40 ) n ++;

			}

			return n > 60 && n;

		}, JOIN_RGB, { timeout: 20000 } );
		assert.ok( ( await pink.jsonValue() ) > 60, 'the bridges are drawn in the join colour' );

		// quality box: the count, both latencies (to the first frame and to the loop)
		const count = page.locator( '#quality li[data-figure=bridges]' );
		assert.equal( await count.getAttribute( 'data-bridges' ), String( bridges.length ) );
		const between = graph.transitions.filter( ( t ) => t.from !== t.to ).length; // skips stay in their motion
		assert.match( await count.textContent(), new RegExp( `^bridges: ${ bridges.length } of ${ between } transitions between motions \\(${ bridges.length } join, 0 shortcut\\)` ) );
		assert.match( await page.textContent( '#quality li[data-figure=latency]' ), new RegExp( `first frame of the motion asked for\\): median ${ f2( q.latency_median_s ) } s, worst ${ f2( q.latency_worst_s ) } s` ) );
		assert.match( await page.textContent( '#quality li[data-figure=loop-latency]' ), new RegExp( `first frame of its loop: median ${ f2( q.loop_latency_median_s ) } s, worst ${ f2( q.loop_latency_worst_s ) } s` ) );

		// transition list: each bridge labelled, with its cost per joint and blend duration
		for ( const [ e, k ] of bridges ) {

			const row = page.locator( `#quality tr[data-index="${ k }"]` );
			assert.equal( await row.getAttribute( 'data-bridge' ), 'join' );
			const cells = await row.locator( 'td' ).allTextContents();
			assert.equal( cells[ 0 ], `t${ k }bridge (join)` );
			assert.equal( cells[ 4 ], f3( e.cost_per_joint ) );
			assert.equal( cells[ 5 ], `${ f2( 2 * e.n / graph.fps ) } s` );
			assert.equal( cells[ 6 ], `${ f2( e.quality.seam_jerk_before ) } → ${ f2( e.quality.seam_jerk_after ) }` );

		}

		// latency per pair: to the first frame, to the loop, the route's motions
		await page.click( '#quality details summary' );
		for ( const l of q.latency ) {

			const cells = await page.locator( `#quality table.latency tr[data-from="${ l.from }"][data-to="${ l.to }"] td` ).allTextContents();
			assert.equal( cells[ 2 ].split( ' (' )[ 0 ], l.median_s === null ? '–' : `${ f2( l.median_s ) } / ${ f2( l.worst_s ) } s` );
			assert.equal( cells[ 3 ], l.loop_median_s === null ? '–' : `${ f2( l.loop_median_s ) } / ${ f2( l.loop_worst_s ) } s` );
			assert.equal( cells[ 4 ], l.via.length ? l.via.join( ' → ' ) : '–' );

		}

		// health: the warnings name each bridge, and a list of them selects one for the inspector
		const warnings = await page.locator( '#health li.warn' ).allTextContents();
		for ( const [ e ] of bridges ) assert.ok( warnings.some( ( w ) => w.startsWith( `bridge ${ e.from } -> ${ e.to } (frame ${ e.from_frame } -> ${ e.to_frame })` ) ), warnings.join( '\n' ) );
		assert.equal( await page.locator( '#health li.bridges button' ).count(), bridges.length );
		const [ e, k ] = bridges[ bridges.length - 1 ];
		await page.locator( '#health li.bridges button' ).last().click();
		assert.equal( await page.evaluate( () => globalThis.kinegraphEditor.editor.selected ), k );
		await page.waitForSelector( '#edge-info[data-kind=join]' );
		const info = Object.fromEntries( await page.$$eval( '#edge-info dt', ( dts ) => dts.map( ( dt ) => [ dt.textContent, dt.nextElementSibling.textContent ] ) ) );
		assert.equal( info.kind, 'bridge (join): synthesized to connect motions that could not reach one another' );
		assert.equal( info.cost, `${ f3( e.cost ) } m · ${ f3( e.cost_per_joint ) } m per joint` );
		assert.equal( info.blend, `${ f2( 2 * e.n / graph.fps ) } s (2 × ${ e.n } frames)` );
		const place = { loop: 'inside the loop', 'before-loop': 'before the loop', 'after-loop': 'after the loop', motion: 'in a motion without a loop' };
		assert.equal( info.leaves, `${ place[ e.leaves ] } (${ e.from } frame ${ e.from_frame })` );
		assert.equal( info.lands, `${ place[ e.lands ] } (${ e.to } frame ${ e.to_frame })` );
		assert.equal( await page.getAttribute( `#quality tr[data-index="${ k }"]`, 'class' ), 'selected bridge join' );
		// the splice preview plays the bridge's longer blend (2n spliced frames of its own n)
		await page.waitForFunction( () => /cost/.test( document.querySelector( '#preview-caption' ).textContent ), null, { timeout: 30000 } );
		await page.screenshot( { path: join( ART, '11-bridges.png' ), fullPage: true } );

		// a loop in the inspector: its kind and blend, no leaves/lands
		await page.locator( '#quality tr[data-loop]' ).first().click();
		await page.waitForSelector( '#edge-info[data-kind=loop]' );
		assert.equal( await page.locator( '#edge-info dt', { hasText: 'leaves' } ).count(), 0 );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

test( 'the bridge labels and latency figures in Japanese', { timeout: 60000 }, async () => {

	const { context, page, errors } = await openInspect( 'ja-JP' );
	try {

		const n = graph.transitions.filter( ( e ) => e.synthesized ).length;
		assert.match( await page.textContent( '#quality li[data-figure=bridges]' ), new RegExp( `^ブリッジ：モーション間の遷移 ${ graph.transitions.filter( ( t ) => t.from !== t.to ).length } 本中 ${ n } 本（接続 ${ n }、近道 0）` ) );
		assert.match( await page.textContent( '#quality li[data-figure=latency]' ), /選んだモーションの最初のフレーム）：中央値 [\d.]+ 秒、最大 [\d.]+ 秒/ );
		assert.match( await page.textContent( '#quality li[data-figure=loop-latency]' ), /ループの最初のフレームまで）：中央値/ );
		assert.equal( await page.locator( '#quality .badge.join', { hasText: 'ブリッジ（接続）' } ).count(), n );
		assert.match( await page.textContent( '.graph-legend li[data-kind=join]' ), /ブリッジ/ );
		await page.locator( '#quality tr.bridge' ).first().click();
		await page.waitForSelector( '#edge-info[data-kind=join]' );
		assert.match( await page.textContent( '#edge-info' ), /出発.*到着/ );
		await page.screenshot( { path: join( ART, '11b-bridges-ja.png' ), fullPage: true } );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

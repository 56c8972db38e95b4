// The editor end to end in real headless Chromium against a real `kinegraph serve` subprocess:
// sign in, upload the nine Kinder-Gator recordings of person p565, build, see the graph and a heat
// map, move one transition and undo it, publish, decode the QR code shown on the page, open that
// URL as a tablet and see the animation play. Screenshots go to artifacts/editor/ for review.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, readdirSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { createRequire } from 'node:module';
import { ART, launch, litShare, pixels, REPO, signIn, startServer, stopServer, TOKEN } from './serve.mjs';
import { assertPageHeaders, watchCsp } from '../csp.mjs';

const KINDERGATOR = resolve( REPO, '../shared/datasets/kinect_v1/kindergator' );
// QR decoding: the jsQR the viewer ships for its scanner (viewer/package.json)
const jsQR = createRequire( import.meta.url )( join( REPO, 'viewer/node_modules/jsqr/dist/jsQR.js' ) );

const missing = ! existsSync( KINDERGATOR );
if ( missing && process.env.CI === 'true' ) throw new Error( `real recordings ${ KINDERGATOR } are missing (expected ../shared/datasets beside the checkout)` );

let server, browser, base;

before( async () => {

	if ( missing ) return;
	mkdirSync( ART, { recursive: true } );
	server = await startServer( { KINEGRAPH_SYNTHETIC_BODY_DEFAULT: 'false' } ); // skeleton-only takes stay so here (bodies: body.browser.test.mjs)
	base = server.base;
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	await stopServer( server );

} );

test( 'author: upload, build, inspect, correct with undo, publish; tablet: scan and play', { skip: missing && 'Kinder-Gator recordings missing', timeout: 170000 }, async () => {

	const files = readdirSync( KINDERGATOR ).filter( ( f ) => f.startsWith( 'POSE-p565_' ) ).sort().map( ( f ) => join( KINDERGATOR, f ) );
	assert.equal( files.length, 9, 'nine Kinder-Gator recordings of p565' );
	const context = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale: 'en-US' } );
	const csp = await watchCsp( context ); // the editor works under its Content-Security-Policy (issue 13)
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	page.on( 'dialog', ( d ) => d.accept() );
	try {

		// sign in (a wrong token is refused first)
		await assertPageHeaders( await page.goto( base + '/' ) );
		await page.fill( '#token', 'not-a-token' );
		await page.click( '#sign-in-form button[type=submit]' );
		await page.waitForFunction( () => document.querySelector( '#sign-in-error' ).textContent.length > 0 );
		await signIn( page, server, { navigate: false } );
		assert.equal( await page.evaluate( () => localStorage.getItem( 'kinegraph.token' ) ), TOKEN );

		// motion library: upload the nine files, each with its own progress bar
		await page.setInputFiles( '#upload-input', files );
		await page.waitForFunction( () => document.querySelectorAll( '#motion-table tr[data-id]' ).length === 9, null, { timeout: 60000 } );
		assert.equal( await page.locator( '#uploads li.done' ).count(), 9 );
		assert.deepEqual( await page.$$eval( '#uploads progress', ( ps ) => ps.map( ( p ) => p.value ) ), Array( 9 ).fill( 1 ) );
		await page.locator( '#motion-table tr[data-id]', { hasText: 'Do two jumping jacks' } ).getByRole( 'button', { name: 'Play' } ).click();
		await page.waitForFunction( () => /\d+ \/ \d+/.test( document.querySelector( '#motion-caption' ).textContent ) );
		await page.waitForTimeout( 500 );
		const lib = await pixels( page, await page.locator( '#motion-canvas' ).screenshot() );
		assert.ok( litShare( lib ) > 0.002, 'the skeleton is drawn in the library player' );
		await page.screenshot( { path: join( ART, '1-library.png' ) } );

		// animation: all nine motions, default preset, one parameter shown; build with stages
		await page.click( '[data-tab=animations]' );
		await page.fill( '#animation-name', 'Exercise corner' );
		for ( const box of await page.locator( '#animation-motions input' ).all() ) await box.check();
		assert.ok( await page.locator( '#param-form input[data-param="window"]' ).count() === 1, 'parameters of the preset are listed' );
		await page.click( '#animation-form button[type=submit]' );
		await page.waitForSelector( '#job[data-status=succeeded]', { state: 'attached', timeout: 90000 } );
		const stages = await page.$$eval( '#job-stages li', ( ls ) => ls.map( ( l ) => l.textContent ) );
		assert.ok( stages.length >= 3, `progress shown stage by stage: ${ stages }` );
		await page.screenshot( { path: join( ART, '2-build.png' ) } );

		// inspect: graph with nine motions, a heat map, timelines, health
		await page.waitForSelector( 'body[data-tab=inspect]' );
		await page.waitForSelector( '#heatmap[data-ready]:not([data-ready=""])', { timeout: 30000 } );
		assert.equal( await page.getAttribute( '#graph-view', 'data-nodes' ), '9' );
		const edges = Number( await page.getAttribute( '#graph-view', 'data-edges' ) );
		assert.ok( edges > 0, 'the graph has transitions' );
		assert.equal( await page.locator( '#timelines canvas' ).count(), 9 );
		assert.ok( await page.locator( '#health li' ).count() >= 1 );
		const heat = await pixels( page, await page.locator( '#heatmap' ).screenshot() );
		assert.ok( litShare( heat ) > 0.2, 'the heat map is painted' );
		await page.screenshot( { path: join( ART, '3-inspect.png' ), fullPage: true } );

		// select transition t0 (its pair is shown in the heat map), move it with a click, undo
		await page.locator( '#quality tr', { hasText: 't0' } ).first().click();
		const original = JSON.parse( await page.getAttribute( '#selection', 'data-transition' ) );
		await page.waitForFunction( ( t ) => document.querySelector( '#heatmap' ).dataset.ready.endsWith( `/${ t.from }/${ t.to }` ), original );
		await page.waitForFunction( () => /cost/.test( document.querySelector( '#preview-caption' ).textContent ), null, { timeout: 20000 } );
		await page.screenshot( { path: join( ART, '4-splice-preview.png' ), fullPage: true } );
		// a loop's splice previews too (its pair is the motion with itself)
		const loopRow = page.locator( '#quality tr[data-loop]' ).first();
		const loopId = await loopRow.getAttribute( 'data-loop' );
		await loopRow.click();
		await page.waitForFunction( ( id ) => document.querySelector( '#heatmap' ).dataset.ready.endsWith( `/${ id }/${ id }` ), loopId );
		await page.waitForFunction( () => /cost/.test( document.querySelector( '#preview-caption' ).textContent ) && /loop/.test( document.querySelector( '#preview-caption' ).textContent ) );
		await page.screenshot( { path: join( ART, '4b-loop-preview.png' ), fullPage: true } );
		await page.locator( '#quality tr', { hasText: 't0' } ).first().click();
		// the animation preview plays the package with the viewer's GraphPlayer; a button switches motion
		await page.waitForSelector( '#player-canvas[data-motion]' );
		await page.click( `#player-motions button[data-index="${ Number( original.from.slice( 1 ) ) - 1 }"]` );
		await page.waitForFunction( ( id ) => document.querySelector( '#player-canvas' ).dataset.motion === id, original.from, { timeout: 20000 } );
		const played = await pixels( page, await page.locator( '#player-canvas' ).screenshot() );
		assert.ok( litShare( played ) > 0.0005, 'the animation preview draws the figure (a skeleton: thin lines)' );
		const box = await page.locator( '#heatmap' ).boundingBox();
		await page.locator( '#heatmap' ).click( { position: { x: box.width * 0.3, y: box.height * 0.6 } } );
		const moved = JSON.parse( await page.getAttribute( '#selection', 'data-transition' ) );
		assert.equal( moved.from, original.from );
		assert.equal( moved.to, original.to );
		assert.notDeepEqual( [ moved.from_frame, moved.to_frame ], [ original.from_frame, original.to_frame ] );
		assert.match( await page.textContent( '#apply' ), /\(1 change\)/ );
		assert.equal( await page.isEnabled( '#undo' ), true );
		await page.screenshot( { path: join( ART, '5-moved.png' ) } );
		await page.click( '#undo' );
		assert.deepEqual( JSON.parse( await page.getAttribute( '#selection', 'data-transition' ) ), original );
		assert.equal( await page.isEnabled( '#apply' ), false, 'nothing left to recompute' );
		assert.equal( await page.isEnabled( '#redo' ), true );

		// redo the move, rename a button, and recompute: a job re-splices, a new version is shown
		const before = await page.getAttribute( 'body', 'data-version' );
		await page.click( '#redo' );
		assert.deepEqual( JSON.parse( await page.getAttribute( '#selection', 'data-transition' ) ), moved );
		await page.fill( '#names input[data-motion=m1]', 'Jumping jacks!' );
		assert.match( await page.textContent( '#apply' ), /\(2 changes\)/ );
		await page.click( '#apply' );
		await page.waitForFunction( ( v ) => document.body.dataset.version && document.body.dataset.version !== v, before, { timeout: 60000 } );
		const rebuilt = await page.evaluate( () => globalThis.kinegraphEditor.editor.graph );
		const edge = rebuilt.transitions.find( ( t ) => t.from === moved.from && t.to === moved.to && t.from_frame === moved.from_frame && t.to_frame === moved.to_frame );
		assert.ok( edge && edge.cost > 0 && edge.quality, 'the moved transition is measured and spliced' );
		assert.ok( ! rebuilt.transitions.some( ( t ) => t.from === original.from && t.to === original.to && t.from_frame === original.from_frame && t.to_frame === original.to_frame ), 'the old one is gone' );
		assert.equal( rebuilt.motions.length, 9 );
		assert.equal( await page.isEnabled( '#apply' ), false );
		await page.screenshot( { path: join( ART, '5b-recomputed.png' ), fullPage: true } );

		// drag the end of a loop on its timeline (one undo step), then undo it
		const loopOf = () => page.evaluate( () => globalThis.kinegraphEditor.editor.draft.loops.m3 );
		const loop = await loopOf();
		const frames = rebuilt.motions.find( ( m ) => m.id === 'm3' ).frames;
		const bar = page.locator( '#timelines canvas[data-motion=m3]' );
		await bar.scrollIntoViewIfNeeded();
		const tb = await bar.boundingBox();
		const at = ( f ) => tb.x + ( f + 0.5 ) / frames * tb.width;
		await page.mouse.move( at( loop.end ), tb.y + tb.height / 2 );
		await page.mouse.down();
		for ( const d of [ 2, 4, 6, 8 ] ) await page.mouse.move( at( loop.end - d ), tb.y + tb.height / 2 );
		await page.mouse.up();
		const dragged = await loopOf();
		assert.equal( dragged.start, loop.start );
		assert.ok( Math.abs( dragged.end - ( loop.end - 8 ) ) <= 1, `loop end dragged from ${ loop.end } to ${ dragged.end }` );
		assert.equal( await page.evaluate( () => globalThis.kinegraphEditor.editor.history.undos.length ), 1, 'a drag is one undo step' );
		await page.keyboard.press( 'Control+z' );
		assert.deepEqual( await loopOf(), loop );

		// publish: a share link and its QR code, shown large; the code decodes to the link
		await page.click( '[data-tab=publish]' );
		await page.click( '#publish-button' );
		await page.waitForFunction( () => document.querySelector( '#qr' ) && document.querySelector( '#qr' ).complete && document.querySelector( '#qr' ).naturalWidth > 0 );
		const qrBox = await page.locator( '#qr' ).boundingBox();
		assert.ok( qrBox.width >= 400, `QR code shown large (${ qrBox.width } px)` );
		await page.screenshot( { path: join( ART, '6-publish.png' ) } );
		const qr = await pixels( page, await page.locator( '#qr' ).screenshot() );
		const code = jsQR( Uint8ClampedArray.from( qr.data ), qr.width, qr.height );
		assert.ok( code, 'the QR code on the page decodes' );
		const url = code.data;
		assert.equal( url, await page.textContent( '#share-url' ) );
		assert.ok( url.startsWith( `${ base }/v/` ), url );
		assert.deepEqual( errors, [] );
		assert.deepEqual( csp, [], 'no CSP violation in the editor (three.js, graph, heat maps, QR image)' );

		// the tablet opens the decoded link and plays the animation
		const tablet = await browser.newContext( { viewport: { width: 1024, height: 768 }, deviceScaleFactor: 1, hasTouch: true, isMobile: true, locale: 'en-US' } );
		try {

			const tcsp = await watchCsp( tablet );
			const tp = await tablet.newPage();
			const terrors = [];
			tp.on( 'pageerror', ( e ) => terrors.push( e.message ) );
			await assertPageHeaders( await tp.goto( url ) );
			await tp.waitForFunction( () => globalThis.kinegraph && globalThis.kinegraph.state.phase === 'playing' && globalThis.kinegraph.state.framesPlayed > 10, null, { timeout: 30000 } );
			const shot = await pixels( tp, await tp.locator( '#view' ).screenshot() );
			assert.ok( litShare( shot ) > 0.002, 'the figure is drawn on the tablet' );
			assert.equal( await tp.locator( '#motions button' ).count(), 9 );
			assert.equal( await tp.locator( '#motions button', { hasText: 'Jumping jacks!' } ).count(), 1, 'the renamed button' );
			await tp.screenshot( { path: join( ART, '7-tablet.png' ) } );
			assert.deepEqual( terrors, [] );
			assert.deepEqual( tcsp, [], 'no CSP violation in the viewer' );

		} finally {

			await tablet.close();

		}

		// revoke: the link stops working
		await page.click( '#share-list button.revoke' );
		await page.waitForSelector( '#share-list li.revoked' );
		const token = url.split( '/v/' )[ 1 ];
		assert.equal( ( await fetch( `${ base }/api/v1/public/${ token }` ) ).status, 410 );

	} finally {

		await context.close();

	}

} );

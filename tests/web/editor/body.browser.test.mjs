// A body for skeleton-only takes (issue 15, item 1), end to end in headless Chromium against a real
// `kinegraph serve` with its default settings: a Kinder-Gator CSV uploaded through the editor gets
// the synthetic actor's body with no further step (the upload list follows the render job; the
// library says "synthetic body"); published, the tablet shows a body. The same take uploaded
// without a body is drawn with volume (bones and joints), not as one-pixel lines. Both measured in
// screenshots of the tablet's canvas: share of lit pixels and the silhouette's height.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, readFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { ART, launch, litBox, litShare, pixels, REPO, signIn, startServer, stopServer } from './serve.mjs';
import { tabletContext } from '../viewer/browser.mjs';

const KG = resolve( REPO, '../shared/datasets/kinect_v1/kindergator/POSE-p565_06-Raise-your-arm-to-one-side-1469182494249.csv' );
const missing = ! existsSync( KG );
if ( missing && process.env.CI === 'true' ) throw new Error( `real recording ${ KG } is missing (expected ../shared/datasets beside the checkout)` );

let server, browser;

const api = ( method, path, body ) => server.api( method, path, body );

const finished = ( jobId ) => server.job( jobId );

before( async () => {

	if ( missing ) return;
	mkdirSync( ART, { recursive: true } );
	server = await startServer();
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	await stopServer( server );

} );

test( 'a Kinder-Gator CSV uploaded in the editor plays on the tablet with a body; without one, with thick bones', { skip: missing && 'Kinder-Gator recording missing', timeout: 170000 }, async () => {

	const editor = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale: 'en-US' } );
	const page = await editor.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	let bodied, bare;
	try {

		await signIn( page, server );
		assert.equal( await page.isChecked( '#opt-synthetic-body' ), true, 'a body is asked for by default' );
		await page.setInputFiles( '#upload-input', KG );
		await page.waitForSelector( '#uploads .body-status.done', { timeout: 120000 } );
		assert.match( await page.textContent( '#uploads .body-status' ), /body: ready/ );
		await page.waitForSelector( '#motion-table tr[data-id] td:has-text("synthetic body")' );
		bodied = await page.getAttribute( '#motion-table tr[data-id]', 'data-id' );
		await page.screenshot( { path: join( ART, '13-synthetic-body-upload.png' ) } );
		assert.deepEqual( errors, [] );

	} finally {

		await editor.close();

	}

	const m = await api( 'GET', `/motions/${ bodied }` );
	assert.equal( m.cloud, 'synthetic' );
	const form = new FormData();
	form.append( 'file', new Blob( [ readFileSync( KG ) ] ), 'bones.csv' );
	bare = ( await api( 'POST', '/motions?synthetic_body=false&name=bones', form ) )[ 0 ];
	assert.equal( bare.cloud, 'none' );
	const anim = await api( 'POST', '/animations', { name: 'Body', motion_ids: [ bodied, bare.id ] } );
	const built = await finished( ( await api( 'POST', `/animations/${ anim.id }/build` ) ).id );
	assert.equal( built.status, 'succeeded', built.error );
	const share = await api( 'POST', '/shares', { animation_id: anim.id } );

	const tablet = await tabletContext( browser );
	const view = await tablet.newPage();
	view.on( 'pageerror', ( e ) => errors.push( e.message ) );
	try {

		await view.goto( `${ server.base }/v/${ share.token }` );
		await view.waitForFunction( () => globalThis.kinegraph.state.phase === 'playing', null, { timeout: 60000 } );
		const shot = async ( name ) => {

			// the canvas alone: the buttons and captions over it hidden for the shot
			const overlays = [ '#top', '#motions', '#tools', '#hint' ];
			await view.evaluate( ( ids ) => {

				for ( const id of ids ) document.querySelector( id ).style.visibility = 'hidden';
				globalThis.kinegraph.state.paused = true; // hold the frame for the shot
				globalThis.kinegraph.readPixels(); // draw it now

			}, overlays );
			const png = await view.screenshot( { path: join( ART, name ) } );
			await view.evaluate( ( ids ) => {

				for ( const id of ids ) document.querySelector( id ).style.visibility = '';
				globalThis.kinegraph.state.paused = false;

			}, overlays );
			const px = await pixels( view, png );
			return { lit: litShare( px ), box: litBox( px ) };

		};

		await view.waitForFunction( () => globalThis.kinegraph.state.motion !== null && globalThis.kinegraph.view.points.visible );
		const body = await shot( '13-tablet-synthetic-body.png' );
		const ids = await view.evaluate( () => globalThis.kinegraph.player.pkg.manifest.motions.map( ( mo ) => mo.id ) );
		// the package's motion of the bare take (the graph names motions by order: m1, m2)
		await view.evaluate( ( id ) => globalThis.kinegraph.request( id ), ids[ 1 ] );
		await view.waitForFunction( ( id ) => globalThis.kinegraph.state.motion === id && globalThis.kinegraph.view.body.group.visible, ids[ 1 ], { timeout: 30000 } );
		const bones = await shot( '13-tablet-thick-bones.png' );
		console.log( `# tablet canvas: synthetic body lit ${ ( 100 * body.lit ).toFixed( 2 ) } %, silhouette ${ ( 100 * body.box.width ).toFixed( 1 ) } x ${ ( 100 * body.box.height ).toFixed( 1 ) } % of the view; ` +
			`bones and joints lit ${ ( 100 * bones.lit ).toFixed( 2 ) } %, ${ ( 100 * bones.box.width ).toFixed( 1 ) } x ${ ( 100 * bones.box.height ).toFixed( 1 ) } %` );
		// a person standing in view: a silhouette a third of the view high or more, with area (not lines)
		assert.ok( body.box.height > 0.3 && body.box.height < 0.95, `body silhouette ${ body.box.height } of the view's height` );
		assert.ok( body.lit > 0.02, `body lit share ${ body.lit }` );
		assert.ok( bones.box.height > 0.3 && bones.box.height < 0.95, `bones silhouette ${ bones.box.height } of the view's height` );
		assert.ok( bones.lit > 0.01, `bones lit share ${ bones.lit } (a one-pixel line skeleton lights well under 1 %)` );
		assert.deepEqual( errors, [] );

	} finally {

		await tablet.close();

	}

} );

// The editor's upload options (issue 18) in real headless Chromium against a real `kinegraph serve`:
// each upload says how the file was read (unit and up axis inferred), the options override that,
// and an option the file's format does not take is refused with the server's message, nothing stored.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { ART, launch, REPO, signIn, startServer, stopServer, TOKEN } from './serve.mjs';

const DATA = join( REPO, 'tests/backend/motion/io/data' );
let server, browser;

before( async () => {

	mkdirSync( ART, { recursive: true } );
	server = await startServer( { KINEGRAPH_SYNTHETIC_BODY_DEFAULT: 'false' } ); // skeleton-only takes stay so here (bodies: body.browser.test.mjs)
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	await stopServer( server );

} );

test( 'uploads report how each file was read; options override it; a misplaced option is refused', { timeout: 90000 }, async () => {

	const context = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale: 'en-US' } );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	const count = async () => ( await ( await fetch( `${ server.base }/api/v1/motions`, { headers: { Authorization: `Bearer ${ TOKEN }` } } ) ).json() ).total;
	const lastStatus = async () => ( await page.locator( '#uploads li' ).last().locator( 'span' ).last().textContent() ).trim();
	try {

		await signIn( page, server );

		// automatic: the z-up millimetre file is read as such, and says so
		await page.setInputFiles( '#upload-input', join( DATA, 'video2bvh_cxk_zup_mm.bvh' ) );
		await page.waitForSelector( '#uploads li.done' );
		assert.match( await lastStatus(), /video2bvh_cxk_zup_mm \(20\) — mm \(inferred\), z up \(inferred\), 1\.2\d m/ );

		// options set in the dialog reach the reader
		await page.click( '#upload-options summary' );
		assert.equal( await page.locator( '#opt-unit option:checked' ).textContent(), 'automatic' );
		await page.selectOption( '#opt-unit', 'mm' );
		await page.selectOption( '#opt-up', 'z' );
		await page.setInputFiles( '#upload-input', join( DATA, 'video2bvh_cxk_zup_mm.bvh' ) );
		await page.waitForFunction( () => document.querySelectorAll( '#uploads li.done' ).length === 2 );
		assert.match( await lastStatus(), /— mm \(as set\), z up \(as set\)/ );
		assert.equal( await count(), 2 );

		// an option the format does not take: the server's 422 is shown, nothing is stored
		await page.selectOption( '#opt-unit', '' );
		await page.selectOption( '#opt-up', '' );
		await page.selectOption( '#opt-body', 'all' );
		await page.setInputFiles( '#upload-input', join( DATA, 'biovision_example.bvh' ) );
		await page.waitForSelector( '#uploads li span.error' );
		assert.match( await page.locator( '#uploads li span.error' ).textContent(), /format 'bvh' has no option body; its options: unit_scale, up/ );
		assert.equal( await count(), 2 );
		await page.screenshot( { path: join( ART, '12-upload-options.png' ) } );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

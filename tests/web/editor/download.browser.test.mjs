// The editor's Download box in real headless Chromium against a real `kinegraph serve`: export the
// built graph of two real takes as BVH (one motion) and as GLB (the whole graph); the export job's
// progress shows, the browser saves the files, and they are what they say.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, readFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { ART, launch, REPO, signIn, startServer, stopServer, TOKEN } from './serve.mjs';

const DATASETS = process.env.KINEGRAPH_DATASETS || resolve( REPO, '..', 'shared', 'datasets' );
const TAKES = [ join( DATASETS, 'kinect_v1', 'msrc12', 'P1_1_1_p06.csv' ),
	join( DATASETS, 'kinect_v1', 'kindergator', 'POSE-p565_06-Raise-your-arm-to-one-side-1469182494249.csv' ) ];

let server, browser;

before( async () => {

	if ( ! TAKES.every( existsSync ) ) {

		if ( process.env.CI === 'true' ) throw new Error( `real recordings missing under ${ DATASETS }` );
		return;

	}

	mkdirSync( ART, { recursive: true } );
	server = await startServer( { KINEGRAPH_SYNTHETIC_BODY_DEFAULT: 'false' } );
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	await stopServer( server );

} );

test( 'the Download box exports BVH and GLB through export jobs and saves the files', { timeout: 180000 }, async ( t ) => {

	if ( ! browser ) return t.skip( 'the real recordings are missing' );
	const context = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale: 'en-US', acceptDownloads: true } );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	try {

		await signIn( page, server );
		await page.setInputFiles( '#upload-input', TAKES );
		await page.waitForFunction( () => document.querySelectorAll( '#motion-table tr[data-id]' ).length === 2, null, { timeout: 60000 } );
		await page.click( '[data-tab=animations]' );
		await page.fill( '#animation-name', 'Export demo' );
		for ( const box of await page.locator( '#animation-motions input' ).all() ) await box.check();
		await page.click( '#animation-submit' );
		await page.waitForSelector( 'body[data-tab=inspect]', { timeout: 90000 } );

		await page.click( '[data-tab=publish]' );
		await page.waitForSelector( '#download-button:not([disabled])' );
		const options = await page.locator( '#download-what option' ).evaluateAll( ( os ) => os.map( ( o ) => o.value ) );
		assert.ok( options.includes( 'motion:m1' ) && options.includes( 'all' ), options.join( ',' ) );

		await page.selectOption( '#download-format', 'bvh' );
		await page.selectOption( '#download-what', 'motion:m1' );
		let saved = page.waitForEvent( 'download', { timeout: 90000 } );
		await page.click( '#download-button' );
		let dl = await saved;
		assert.match( dl.suggestedFilename(), /^Export-demo-m1\.bvh$/ );
		const bvh = readFileSync( await dl.path(), 'utf8' );
		assert.ok( bvh.startsWith( 'HIERARCHY\nROOT HipCenter' ) );
		const [ anim ] = await ( await fetch( `${ server.base }/api/v1/animations`, { headers: { Authorization: `Bearer ${ TOKEN }` } } ) ).json();
		const graph = await ( await fetch( `${ server.base }/api/v1/animations/${ anim.id }/graph`, { headers: { Authorization: `Bearer ${ TOKEN }` } } ) ).json();
		const m1 = graph.motions.find( ( m ) => m.id === 'm1' );
		assert.ok( bvh.includes( `\nFrames: ${ m1.frames }\n` ), `the BVH holds m1's ${ m1.frames } frames` );
		assert.equal( bvh.trim().split( '\n' ).length, bvh.split( '\n' ).indexOf( `Frames: ${ m1.frames }` ) + 2 + m1.frames );
		await page.waitForFunction( () => /Exported: /.test( document.getElementById( 'download-status' ).textContent ) );

		await page.selectOption( '#download-format', 'glb' );
		await page.selectOption( '#download-what', 'all' );
		saved = page.waitForEvent( 'download', { timeout: 90000 } );
		await page.click( '#download-button' );
		dl = await saved;
		assert.match( dl.suggestedFilename(), /\.glb$/ );
		const glb = readFileSync( await dl.path() );
		assert.equal( glb.subarray( 0, 4 ).toString( 'latin1' ), 'glTF' );
		// the list shows both exports with their files; the GLB's state machine is one of them
		await page.waitForFunction( () => document.querySelectorAll( '#download-list li[data-status=succeeded]' ).length === 2 );
		const listed = await page.locator( '#download-list li' ).allTextContents();
		assert.ok( listed.some( ( s ) => s.includes( 'statemachine.json' ) ), listed.join( ' | ' ) );
		await page.screenshot( { path: join( ART, '40-download.png' ) } );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

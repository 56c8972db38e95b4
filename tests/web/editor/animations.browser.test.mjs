// Animation settings in real headless Chromium against a real `kinegraph serve`: create with the
// paper preset and a parameter override, see the saved settings again in the form, change them,
// save and build again.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdirSync, rmSync } from 'node:fs';
import { join } from 'node:path';
import { ART, demoMotionFiles, launch, signIn, startServer, stopServer, TOKEN } from './serve.mjs';

let server, browser, files;

before( async () => {

	mkdirSync( ART, { recursive: true } );
	files = demoMotionFiles( 2 ); // two synthetic demo motions, skeletons only
	server = await startServer( { KINEGRAPH_SYNTHETIC_BODY_DEFAULT: 'false' } ); // skeleton-only takes stay so here (bodies: body.browser.test.mjs)
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	await stopServer( server );
	if ( files ) rmSync( files, { recursive: true, force: true } );

} );

test( 'an animation keeps its preset and overrides; the form shows them again and saves changes', { timeout: 90000 }, async () => {

	const context = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale: 'en-US' } );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	const api = async ( path ) => ( await fetch( `${ server.base }/api/v1${ path }`, { headers: { Authorization: `Bearer ${ TOKEN }` } } ) ).json();
	try {

		await signIn( page, server );
		const names = spawnSync( 'ls', [ files ] ).stdout.toString().trim().split( '\n' );
		await page.setInputFiles( '#upload-input', names.map( ( n ) => join( files, n ) ) );
		await page.waitForFunction( () => document.querySelectorAll( '#motion-table tr[data-id]' ).length === 2 );

		await page.click( '[data-tab=animations]' );
		await page.fill( '#animation-name', 'Paper demo' );
		for ( const box of await page.locator( '#animation-motions input' ).all() ) await box.check();
		await page.selectOption( '#animation-preset', 'paper' );
		await page.click( '#param-details summary' );
		await page.fill( '#param-form input[data-param="window"]', '7' );
		await page.click( '#animation-submit' );
		await page.waitForSelector( 'body[data-tab=inspect]', { timeout: 60000 } );
		let [ anim ] = await api( '/animations' );
		assert.equal( anim.preset, 'paper' );
		assert.deepEqual( anim.overrides, { window: 7 }, 'only the changed parameter is an override' );
		const graph = await api( `/animations/${ anim.id }/graph` );
		assert.equal( graph.params.window, 7 );
		assert.match( graph.params.name, /^paper/ );

		// the settings come back in the form; change them and build again
		await page.click( '[data-tab=animations]' );
		await page.locator( '#animation-list li', { hasText: 'Paper demo' } ).locator( 'button.settings' ).click();
		assert.equal( await page.inputValue( '#animation-name' ), 'Paper demo' );
		assert.equal( await page.inputValue( '#animation-preset' ), 'paper' );
		assert.equal( await page.inputValue( '#param-form input[data-param="window"]' ), '7' );
		assert.equal( await page.locator( '#animation-motions input:checked' ).count(), 2 );
		await page.screenshot( { path: join( ART, '10-animation-settings.png' ) } );
		await page.selectOption( '#animation-preset', 'default' );
		await page.fill( '#animation-name', 'Default demo' );
		await page.click( '#animation-submit' );
		await page.waitForFunction( ( v ) => document.body.dataset.version && document.body.dataset.version !== v, anim.current_version_id, { timeout: 60000 } );
		const all = await api( '/animations' );
		assert.equal( all.length, 1, 'saved, not a new animation' );
		[ anim ] = all;
		assert.equal( anim.name, 'Default demo' );
		assert.equal( anim.preset, 'default' );
		assert.deepEqual( anim.overrides, {} );
		assert.equal( ( await api( `/animations/${ anim.id }/versions` ) ).length, 2 );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

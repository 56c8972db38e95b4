// Accessibility (issue 15, item 4) in real headless Chromium against a real `kinegraph serve` with
// a built and published animation (viewer/make_share.py): axe-core finds no serious or critical
// violation on the editor (sign-in, library, inspect panel with an animation open) nor on the
// tablet viewer; and every correction can be made from the keyboard and number fields alone:
// a loop's first and last frame, a transition's frames, a new transition, undo and redo.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { startKinegraph } from './viewer/kinegraph-server.mjs';
import { launch, tabletContext } from './viewer/browser.mjs';

const AXE = readFileSync( createRequire( import.meta.url ).resolve( 'axe-core/axe.min.js' ), 'utf8' );
let server, browser;

before( async () => {

	server = await startKinegraph( { points: 400 } );
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	if ( server ) await server.close();

} );

/** axe-core's violations of the page as it is now: [{ id, impact, nodes, help }]. Evaluated through
 * the DevTools protocol (the page's Content-Security-Policy forbids inline scripts, rightly). */
async function axe( page ) {

	await page.evaluate( AXE );
	return page.evaluate( async () => ( await globalThis.axe.run( document, { resultTypes: [ 'violations' ] } ) ).violations
		.map( ( v ) => ( { id: v.id, impact: v.impact, help: v.help, nodes: v.nodes.map( ( n ) => n.target.join( ' ' ) ).slice( 0, 5 ) } ) ) );

}

function assertNoSerious( violations, where ) {

	const serious = violations.filter( ( v ) => v.impact === 'serious' || v.impact === 'critical' );
	console.log( `# axe ${ where }: ${ violations.length } violation(s), ${ serious.length } serious or critical${ violations.length ? ': ' + violations.map( ( v ) => `${ v.id } (${ v.impact })` ).join( ', ' ) : '' }` );
	assert.deepEqual( serious, [], `${ where }: serious accessibility violations` );

}

test( 'editor: no serious axe violations; loops and transitions edited from the keyboard', { timeout: 120000 }, async () => {

	const context = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale: 'en-US' } );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	try {

		await page.goto( server.url + '/' );
		assertNoSerious( await axe( page ), 'editor sign-in' );
		// sign in from the keyboard: the token field, then Enter
		await page.focus( '#token' );
		await page.keyboard.type( server.admin );
		await page.keyboard.press( 'Enter' );
		await page.waitForSelector( '#tabs:not([hidden])' );
		await page.waitForSelector( '#motion-table tr[data-id]' );
		assertNoSerious( await axe( page ), 'editor library' );
		await page.click( '[data-tab=animations]' );
		await page.locator( '#animation-list li', { hasText: 'Exercise corner' } ).locator( 'button.open' ).click();
		await page.waitForSelector( 'body[data-tab=inspect]' );
		await page.waitForSelector( '#loop-fields input' );
		assertNoSerious( await axe( page ), 'editor inspect' );

		const pending = () => page.evaluate( () => document.getElementById( 'apply' ).textContent );
		const before = await pending();
		// a loop from number fields: type the first and last frame of m1's loop
		const start = page.locator( '#loop-start-m1' );
		const end = page.locator( '#loop-end-m1' );
		const old = { start: Number( await start.inputValue() ), end: Number( await end.inputValue() ) };
		const want = { start: old.start + 2, end: old.end - 3 };
		await start.focus();
		await page.keyboard.press( 'Control+A' );
		await page.keyboard.type( String( want.start ) );
		await page.keyboard.press( 'Tab' ); // commits the field (change), focus moves to the next label's field
		await page.keyboard.press( 'Control+A' );
		await page.keyboard.type( String( want.end ) );
		await page.keyboard.press( 'Tab' );
		await page.waitForFunction( ( b ) => document.getElementById( 'apply' ).textContent !== b, before );
		assert.match( await page.textContent( '#timelines' ) + await page.textContent( '#names' ), new RegExp( `${ want.start }.${ want.end }` ), 'the loop label shows the typed loop' );

		// a transition picked from the list, its frames typed
		const pick = page.locator( '#transition-pick' );
		const options = await pick.locator( 'option' ).count();
		assert.ok( options >= 2, 'the graph has transitions to pick' );
		await pick.focus();
		await page.keyboard.press( 'ArrowDown' ); // the first transition
		await page.waitForFunction( () => ! document.getElementById( 'sel-from_frame' ).disabled );
		const sel = JSON.parse( await page.getAttribute( '#selection', 'data-transition' ) );
		const from = page.locator( '#sel-from_frame' );
		await from.focus();
		await page.keyboard.press( 'ArrowUp' ); // one frame later
		await page.keyboard.press( 'Tab' );
		await page.waitForFunction( ( f ) => JSON.parse( document.getElementById( 'selection' ).dataset.transition || 'null' )?.from_frame === f, sel.from_frame + 1 );

		// a new transition from the form, with Enter
		const count = await pick.locator( 'option' ).count();
		await page.selectOption( '#add-from', 'm2' );
		await page.selectOption( '#add-to', 'm1' );
		await page.focus( '#add-from-frame' );
		await page.keyboard.type( '30' );
		await page.focus( '#add-to-frame' );
		await page.keyboard.type( '40' );
		await page.keyboard.press( 'Enter' );
		await page.waitForFunction( ( n ) => document.querySelectorAll( '#transition-pick option' ).length === n + 1, count );
		assert.deepEqual( JSON.parse( await page.getAttribute( '#selection', 'data-transition' ) ), { from: 'm2', to: 'm1', from_frame: 30, to_frame: 40 } );
		// an out-of-range frame is refused with a message, nothing changes
		await page.focus( '#sel-to_frame' );
		await page.keyboard.press( 'Control+A' );
		await page.keyboard.type( '99999' );
		await page.keyboard.press( 'Tab' );
		await page.waitForFunction( () => /outside/.test( document.body.textContent ) );
		assert.equal( await page.inputValue( '#sel-to_frame' ), '40' );

		// undo from the keyboard: the added transition, the moved frame, the loop; redo brings the loop's first frame back
		await page.focus( '#undo' );
		for ( let i = 0; i < 10 && ! await page.isDisabled( '#undo' ); i ++ ) await page.keyboard.press( 'Control+z' );
		assert.equal( await page.isDisabled( '#undo' ), true, 'everything undone' );
		await page.waitForFunction( ( n ) => document.querySelectorAll( '#transition-pick option' ).length === n, count );
		assert.equal( Number( await start.inputValue() ), old.start );
		assert.equal( Number( await end.inputValue() ), old.end );
		assert.equal( await pending(), before );
		await page.keyboard.press( 'Control+y' );
		assert.equal( Number( await start.inputValue() ), want.start );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

test( 'viewer: no serious axe violations on the tablet page', { timeout: 60000 }, async () => {

	const context = await tabletContext( browser );
	const page = await context.newPage();
	try {

		await page.goto( `${ server.url }/v/${ server.share.token }` );
		await page.waitForFunction( () => globalThis.kinegraph && globalThis.kinegraph.state.phase === 'playing', null, { timeout: 30000 } );
		assertNoSerious( await axe( page ), 'viewer' );

	} finally {

		await context.close();

	}

} );

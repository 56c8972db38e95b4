// Japanese in the editor (issue 15, item 2) in real headless Chromium: with a Japanese browser the
// labels and a server's error message are Japanese, and they render as glyphs, not as the empty
// boxes ("tofu") of a machine without a CJK font (Debian fonts-noto-cjk, installed by `make
// setup`). Checked in screenshots: each character of a label, shot alone in the label's font, must
// look unlike every other one and unlike a character no font has (which draws the same box for
// every character).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { ART, launch, pixels, signIn, startServer, stopServer } from './serve.mjs';

let server, browser;

before( async () => {

	mkdirSync( ART, { recursive: true } );
	server = await startServer();
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	await stopServer( server );

} );

// screenshots of each character of `text`, drawn alone in the font of `selector`, plus one of a
// private-use character no font draws: [{ char, key }] where key fingerprints the dark pixels
async function glyphShots( page, selector, text ) {

	const chars = [ ...text ].filter( ( c ) => c.trim() );
	await page.evaluate( ( { selector, chars } ) => {

		const font = getComputedStyle( document.querySelector( selector ) ).fontFamily;
		const box = document.createElement( 'div' );
		box.id = 'glyphs';
		for ( const c of chars ) {

			const s = document.createElement( 'span' );
			s.textContent = c;
			Object.assign( s.style, { display: 'inline-block', width: '60px', height: '60px', font: `40px/60px ${ font }`, color: '#000', background: '#fff', textAlign: 'center' } );
			box.append( s );

		}

		Object.assign( box.style, { position: 'fixed', left: '0', top: '0', background: '#fff', zIndex: 99 } );
		document.body.append( box );

	}, { selector, chars: [ ...chars, '\u{F8FF}\u{E123}'.slice( 0, 1 ), '\u{E123}' ] } );
	const shots = [];
	const spans = page.locator( '#glyphs span' );
	for ( let i = 0; i < chars.length + 2; i ++ ) {

		const px = await pixels( page, await spans.nth( i ).screenshot() );
		let key = '';
		let dark = 0;
		for ( let k = 0; k < px.data.length; k += 4 ) {

			const on = px.data[ k ] < 128;
			key += on ? '1' : '0';
			if ( on ) dark ++;

		}

		shots.push( { char: i < chars.length ? chars[ i ] : `U+${ ( i === chars.length ? 0xF8FF : 0xE123 ).toString( 16 ) }`, key, dark } );

	}

	await page.evaluate( () => document.getElementById( 'glyphs' ).remove() );
	return { glyphs: shots.slice( 0, chars.length ), missing: shots.slice( chars.length ) };

}

function assertGlyphs( { glyphs, missing }, what ) {

	const distinct = new Set( glyphs.map( ( g ) => g.key ) );
	const missingKeys = new Set( missing.map( ( g ) => g.key ) );
	const chars = [ ...new Set( glyphs.map( ( g ) => g.char ) ) ];
	assert.equal( distinct.size, chars.length, `${ what }: each character draws its own shape (${ distinct.size } shapes for ${ chars.length } characters)` );
	for ( const g of glyphs ) {

		assert.ok( g.dark > 20, `${ what }: “${ g.char }” draws something` );
		assert.ok( ! missingKeys.has( g.key ), `${ what }: “${ g.char }” draws the box of a missing glyph` );

	}

}

test( 'Japanese labels and server messages render as glyphs, not boxes', { timeout: 90000 }, async () => {

	const context = await browser.newContext( { viewport: { width: 1200, height: 800 }, locale: 'ja-JP' } );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	try {

		await page.goto( server.base + '/' );
		const label = ( await page.textContent( '#sign-in-form label span' ) ).trim();
		assert.equal( label, 'アカウントトークン' );
		// a server message: a wrong token is refused with the code auth.unknown_token, shown in Japanese
		await page.fill( '#token', 'not-a-token-of-this-server' );
		await page.click( '#sign-in-form button[type=submit]' );
		await page.waitForFunction( () => document.querySelector( '#sign-in-error' ).textContent.length > 0 );
		const error = await page.textContent( '#sign-in-error' );
		assert.match( error, /このトークンは存在しないか、取り消されています/ );
		await page.screenshot( { path: join( ART, '14-japanese.png' ) } );
		assertGlyphs( await glyphShots( page, '#sign-in-form label span', label ), 'label' );
		assertGlyphs( await glyphShots( page, '#sign-in-error', 'トークン存在取消' ), 'server message' );

		// signed in, the library's labels are Japanese too
		await signIn( page, server, { navigate: false } );
		const upload = ( await page.textContent( '#library label.upload span' ) ).trim();
		assert.equal( upload, '収録ファイルをアップロード' );
		assertGlyphs( await glyphShots( page, '#library label.upload span', upload ), 'upload label' );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

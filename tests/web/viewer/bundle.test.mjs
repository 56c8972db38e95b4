// What the viewer ships: the service worker's app files (cached at install, so an offline reload
// has every module) are exactly the files the page can load, and no shipped module carries the
// test-only helpers (they live in tests/web/viewer/playback-helpers.mjs).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, readdirSync, existsSync } from 'node:fs';
import { join, dirname, normalize } from 'node:path';
import { REPO } from './fixture.mjs';

const VIEWER = join( REPO, 'viewer' );
const sw = readFileSync( join( VIEWER, 'sw.js' ), 'utf8' );
const appFiles = JSON.parse( sw.match( /const APP_FILES = (\[[^\]]*\]);/ )[ 1 ].replace( /'/g, '"' ).replace( /,\s*\]/, ']' ) );

// the relative imports (static, dynamic, workers) of a module, as paths under viewer/
function importsOf( rel ) {

	const text = readFileSync( join( VIEWER, rel ), 'utf8' );
	const found = [];
	for ( const m of text.matchAll( /(?:from|import\s*\(|new URL\()\s*'(\.{1,2}\/[^']+)'/g ) ) found.push( normalize( join( dirname( rel ), m[ 1 ] ) ) );
	return found;

}

test( 'the service worker caches every module the page loads, and every source file is one of them', () => {

	const seen = new Set();
	const todo = [ 'src/app.js' ];
	while ( todo.length ) {

		const rel = todo.pop();
		if ( seen.has( rel ) || ! rel.endsWith( '.js' ) || rel.startsWith( 'node_modules' ) ) continue;
		seen.add( rel );
		assert.ok( existsSync( join( VIEWER, rel ) ), `${ rel } is imported but missing` );
		todo.push( ...importsOf( rel ) );

	}

	for ( const rel of seen ) assert.ok( appFiles.includes( rel ), `${ rel } is loaded by the page but not in sw.js APP_FILES` );
	const sources = readdirSync( join( VIEWER, 'src' ) ).filter( ( f ) => f.endsWith( '.js' ) ).map( ( f ) => `src/${ f }` );
	for ( const rel of sources ) assert.ok( appFiles.includes( rel ), `${ rel } is not in sw.js APP_FILES` );
	for ( const rel of appFiles ) assert.ok( existsSync( join( VIEWER, rel ) ), `sw.js APP_FILES names ${ rel }, which does not exist` );
	// player.js is the editor's entry (not the page's): everything else is reached from app.js
	assert.deepEqual( sources.filter( ( rel ) => ! seen.has( rel ) ), [ 'src/player.js' ] );

} );

test( 'no shipped module carries the test-only helpers', async () => {

	for ( const f of readdirSync( join( VIEWER, 'src' ) ).filter( ( n ) => n.endsWith( '.js' ) ) ) {

		const text = readFileSync( join( VIEWER, 'src', f ), 'utf8' );
		for ( const name of [ 'requestWaits', 'median', 'readPoint' ] ) assert.ok( ! new RegExp( `\\b${ name }\\b` ).test( text ), `viewer/src/${ f } mentions ${ name }` );

	}

	const player = await import( '../../../viewer/src/player.js' );
	for ( const name of [ 'requestWaits', 'median' ] ) assert.equal( player[ name ], undefined );

} );

// Shared helpers of the viewer tests: a package made by the Python encoder, and a fetch that reads it.
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { loadPackage } from '../../../viewer/src/block-loader.js';

export const HERE = dirname( fileURLToPath( import.meta.url ) );
export const REPO = resolve( HERE, '..', '..', '..' );
export const PYTHON = process.env.KINEGRAPH_PYTHON || join( REPO, '.venv', 'bin', 'python' );

/** Encode the fixture package into a fresh temporary folder; returns { dir, truth, cleanup }. */
export function makeFixture( points = 2000, extra = [] ) {

	if ( ! existsSync( PYTHON ) ) throw new Error( `no Python at ${ PYTHON }: run 'make setup' (or set KINEGRAPH_PYTHON)` );
	const dir = mkdtempSync( join( tmpdir(), 'kg-viewer-' ) );
	execFileSync( PYTHON, [ join( HERE, 'make_fixture.py' ), dir, '--points', String( points ), ...extra ], { stdio: [ 'ignore', 'inherit', 'inherit' ] } );
	const truth = JSON.parse( readFileSync( join( dir, 'truth.json' ), 'utf8' ) );
	return { dir, truth, cleanup: () => rmSync( dir, { recursive: true, force: true } ) };

}

/** A fetch over a folder (what loadPackage needs: ok, status, json(), arrayBuffer()). */
export function folderFetch( dir ) {

	return async ( url ) => {

		const name = url.slice( url.lastIndexOf( '/' ) + 1 );
		const path = join( dir, name );
		if ( ! existsSync( path ) ) return { ok: false, status: 404 };
		const data = readFileSync( path );
		return {
			ok: true,
			status: 200,
			json: async () => JSON.parse( data.toString( 'utf8' ) ),
			arrayBuffer: async () => data.buffer.slice( data.byteOffset, data.byteOffset + data.byteLength ),
		};

	};

}

/**
 * The fixture package of a test file, loaded whole: `before` makes it, `after` removes it (the
 * node:test hooks); `.fx` and `.pkg` are set once the tests run.
 */
export function wholeFixture( { before, after }, points = 2000 ) {

	const held = { fx: null, pkg: null };
	before( async () => {

		held.fx = makeFixture( points );
		held.pkg = await loadPackage( 'pkg/', { fetch: folderFetch( held.fx.dir ) } );

	} );
	after( () => held.fx && held.fx.cleanup() );
	return held;

}

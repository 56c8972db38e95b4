// Shared by the editor's browser tests: a real `kinegraph serve` subprocess on a free port of
// 127.0.0.1 (admin token preset, data in a fresh temporary folder), headless Chromium, pixel helpers.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

export const REPO = resolve( dirname( fileURLToPath( import.meta.url ) ), '../../..' );
export const ART = join( REPO, 'artifacts', 'editor' );
export const TOKEN = 'editor-e2e-admin-token-0123456789abcdef';
const ARGS = [ '--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run' ];

export function launch() {

	return chromium.launch( { executablePath: process.env.CHROMIUM || '/usr/bin/chromium', args: ARGS } );

}

function freePort() {

	return new Promise( ( ok, fail ) => {

		const s = createServer();
		s.once( 'error', fail );
		s.listen( 0, '127.0.0.1', () => {

			const { port } = s.address();
			s.close( () => ok( port ) );

		} );

	} );

}

/** Start `kinegraph serve` (extra environment `env`); resolves to { base, proc, data } once the API answers. */
export async function startServer( env = {} ) {

	const port = await freePort();
	const data = mkdtempSync( join( tmpdir(), 'kinegraph-editor-' ) );
	const base = `http://127.0.0.1:${ port }`;
	const proc = spawn( join( REPO, '.venv/bin/kinegraph' ), [ 'serve', '--data', data, '--port', String( port ) ], {
		env: { ...process.env, KINEGRAPH_ADMIN_TOKEN: TOKEN, KINEGRAPH_PUBLIC_BASE_URL: base, ...env },
		stdio: [ 'ignore', 'ignore', 'pipe' ],
	} );
	let log = '';
	proc.stderr.on( 'data', ( d ) => ( log = ( log + d ).slice( - 4000 ) ) );
	const server = { base, proc, data };
	const t0 = Date.now();
	for ( ;; ) {

		if ( proc.exitCode !== null ) throw new Error( `kinegraph serve exited: ${ log }` );
		try {

			const r = await fetch( `${ base }/api/v1/tokens/me`, { headers: { Authorization: `Bearer ${ TOKEN }` } } );
			if ( r.ok ) return server;

		} catch { /* not up yet */ }

		// generous: on a busy machine (a fresh clone compiling its bytecode, other test runs) the
		// server's imports and migrations alone took over 30 s
		if ( Date.now() - t0 > 120000 ) {

			await stopServer( server );
			throw new Error( `kinegraph serve did not answer within 120 s: ${ log }` );

		}

		await new Promise( ( r ) => setTimeout( r, 200 ) );

	}

}

/** Stop the server (SIGTERM, SIGKILL after 8 s) and remove its data folder. */
export async function stopServer( server ) {

	if ( ! server ) return;
	const { proc } = server;
	if ( proc.exitCode === null && proc.signalCode === null ) {

		const exited = new Promise( ( r ) => proc.once( 'exit', r ) );
		proc.kill( 'SIGTERM' );
		const t = setTimeout( () => proc.kill( 'SIGKILL' ), 8000 );
		await exited;
		clearTimeout( t );

	}

	rmSync( server.data, { recursive: true, force: true } );

}

/** RGBA pixels of a PNG (decoded by the browser of `page`): { width, height, data: Uint8Array }. */
export async function pixels( page, png ) {

	return page.evaluate( async ( b64 ) => {

		const img = new Image();
		img.src = `data:image/png;base64,${ b64 }`;
		await img.decode();
		const c = document.createElement( 'canvas' );
		c.width = img.width;
		c.height = img.height;
		const ctx = c.getContext( '2d' );
		ctx.drawImage( img, 0, 0 );
		// as base64, not as an array of numbers: a million pixels as JSON numbers take the
		// DevTools protocol tens of seconds on a busy machine, a base64 string a fraction of one
		const data = ctx.getImageData( 0, 0, c.width, c.height ).data;
		let bin = '';
		for ( let i = 0; i < data.length; i += 0x8000 ) bin += String.fromCharCode.apply( null, data.subarray( i, i + 0x8000 ) );
		return { width: c.width, height: c.height, rgba: btoa( bin ) };

	}, png.toString( 'base64' ) ).then( ( { width, height, rgba } ) => ( { width, height, data: new Uint8Array( Buffer.from( rgba, 'base64' ) ) } ) );

}

/** Share of pixels that differ clearly from the top-left (background) pixel. */
export function litShare( px ) {

	const d = px.data;
	let lit = 0;
	for ( let i = 0; i < d.length; i += 4 ) if ( Math.abs( d[ i ] - d[ 0 ] ) + Math.abs( d[ i + 1 ] - d[ 1 ] ) + Math.abs( d[ i + 2 ] - d[ 2 ] ) > 60 ) lit ++;
	return lit / ( px.width * px.height );

}

/** Bounding box of the pixels litShare counts: { x0, y0, x1, y1, width, height } (shares of the image), or null. */
export function litBox( px ) {

	const d = px.data;
	let x0 = px.width, y0 = px.height, x1 = - 1, y1 = - 1;
	for ( let y = 0; y < px.height; y ++ ) for ( let x = 0; x < px.width; x ++ ) {

		const i = ( y * px.width + x ) * 4;
		if ( Math.abs( d[ i ] - d[ 0 ] ) + Math.abs( d[ i + 1 ] - d[ 1 ] ) + Math.abs( d[ i + 2 ] - d[ 2 ] ) <= 60 ) continue;
		if ( x < x0 ) x0 = x;
		if ( x > x1 ) x1 = x;
		if ( y < y0 ) y0 = y;
		if ( y > y1 ) y1 = y;

	}

	return x1 < 0 ? null : { x0, y0, x1, y1, width: ( x1 - x0 + 1 ) / px.width, height: ( y1 - y0 + 1 ) / px.height };

}

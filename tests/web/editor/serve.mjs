// Shared by the editor's browser tests: the real `kinegraph serve` of ../kinegraph.mjs, headless
// Chromium (../chromium.mjs), where screenshots go, pixel helpers.
import { spawnSync } from 'node:child_process';
import { mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { REPO } from '../kinegraph.mjs';

export { REPO, TOKEN, startServer, stopServer } from '../kinegraph.mjs';
export { launch } from '../chromium.mjs';
export const ART = join( REPO, 'artifacts', 'editor' );

/** Sign in to the editor of `server` with its admin token (first opening the editor unless `navigate` is false). */
export async function signIn( page, server, { navigate = true } = {} ) {

	if ( navigate ) await page.goto( server.base + '/' );
	await page.fill( '#token', server.token );
	await page.click( '#sign-in-form button[type=submit]' );
	await page.waitForSelector( '#tabs:not([hidden])' );

}

/** A fresh folder with the first `count` synthetic demo motions, skeletons only, as kinegraph .npz files. */
export function demoMotionFiles( count = 2 ) {

	const dir = mkdtempSync( join( tmpdir(), 'kinegraph-editor-motions-' ) );
	const py = spawnSync( join( REPO, '.venv/bin/python' ), [ '-c', `
import sys
from kinegraph.motion.io import save_npz
from kinegraph.motion.synth.synthetic import demo_motions
for m in demo_motions()[:int(sys.argv[2])]:
    save_npz(m.replace(points=None, point_offsets=None, colors=None), sys.argv[1] + "/" + m.name.replace(" ", "_") + ".npz")
`, dir, String( count ) ] );
	if ( py.status !== 0 ) throw new Error( `writing the demo motions failed: ${ py.stderr }` );
	return dir;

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

// A real `kinegraph serve` for the browser tests: the embedded default (SQLite and a blob folder in
// a fresh temporary data folder, in-process jobs) on a free loopback port, with a preset admin
// token, and its REST API (`server.api`, `server.job`). Every browser test that needs a server
// starts it here.
import { spawn } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const REPO = resolve( dirname( fileURLToPath( import.meta.url ) ), '../..' );
export const TOKEN = 'editor-e2e-admin-token-0123456789abcdef';
const KINEGRAPH = join( REPO, '.venv', 'bin', 'kinegraph' );
// generous: on a busy machine (a fresh clone compiling its bytecode, other test runs) the server's
// imports and migrations alone took over 30 s
const START_MS = 120000;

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

/**
 * Start `kinegraph serve` (extra environment `env`; admin token `token`) and wait until its API
 * answers the token. Resolves to the server: { base, url (the same), token, admin (the same), proc,
 * data, log(), close(), api( method, path, body ), job( id ) }.
 */
export async function startServer( env = {}, { token = TOKEN } = {} ) {

	if ( ! existsSync( KINEGRAPH ) ) throw new Error( `no ${ KINEGRAPH }: run 'make setup'` );
	const port = await freePort();
	const data = mkdtempSync( join( tmpdir(), 'kinegraph-serve-' ) );
	const base = `http://127.0.0.1:${ port }`;
	const proc = spawn( KINEGRAPH, [ 'serve', '--data', data, '--port', String( port ), '--host', '127.0.0.1' ], {
		env: { ...process.env, KINEGRAPH_ADMIN_TOKEN: token, KINEGRAPH_PUBLIC_BASE_URL: base, ...env },
		stdio: [ 'ignore', 'pipe', 'pipe' ],
		detached: true, // its own process group: stopping it ends its job pool too
	} );
	let log = '';
	const keep = ( d ) => ( log = ( log + d ).slice( - 20000 ) );
	proc.stdout.on( 'data', keep );
	proc.stderr.on( 'data', keep );
	const exited = new Promise( ( ok ) => proc.once( 'exit', ok ) );
	const server = { base, url: base, token, admin: token, proc, data, exited, log: () => log };
	server.close = () => stopServer( server );
	server.api = ( method, path, body ) => request( server, method, path, body );
	server.job = ( id ) => jobDone( server, id );
	const t0 = Date.now();
	for ( ;; ) {

		if ( proc.exitCode !== null ) {

			await stopServer( server );
			throw new Error( `kinegraph serve exited (${ proc.exitCode }): ${ log }` );

		}

		try {

			const r = await fetch( `${ base }/api/v1/tokens/me`, { headers: { Authorization: `Bearer ${ token }` } } );
			if ( r.ok ) return server;

		} catch { /* not up yet */ }

		if ( Date.now() - t0 > START_MS ) {

			await stopServer( server );
			throw new Error( `kinegraph serve did not answer within ${ START_MS / 1000 } s: ${ log }` );

		}

		await new Promise( ( r ) => setTimeout( r, 200 ) );

	}

}

/** Stop the server's process group (SIGTERM, SIGKILL after 8 s) and remove its data folder. */
export async function stopServer( server ) {

	if ( ! server ) return;
	const { proc } = server;
	const signal = ( s ) => {

		try {

			process.kill( - proc.pid, s );

		} catch { /* gone */ }

	};

	if ( proc.exitCode === null && proc.signalCode === null ) {

		signal( 'SIGTERM' );
		const t = setTimeout( () => signal( 'SIGKILL' ), 8000 );
		await server.exited;
		clearTimeout( t );

	}

	rmSync( server.data, { recursive: true, force: true } );

}

/** A REST call as the admin: JSON (or FormData) in, parsed JSON out; throws with the answer on an error status. */
async function request( server, method, path, body ) {

	const init = { method, headers: { Authorization: `Bearer ${ server.token }` } };
	if ( body instanceof FormData ) init.body = body;
	else if ( body !== undefined ) {

		init.headers[ 'Content-Type' ] = 'application/json';
		init.body = JSON.stringify( body );

	}

	const r = await fetch( `${ server.base }/api/v1${ path }`, init );
	const text = await r.text();
	if ( ! r.ok ) throw new Error( `${ method } ${ path }: HTTP ${ r.status } ${ text }` );
	return text ? JSON.parse( text ) : null;

}

/** The job once it has ended (polled; the test's own timeout bounds the wait). */
async function jobDone( server, id ) {

	for ( ;; ) {

		const j = await request( server, 'GET', `/jobs/${ id }` );
		if ( [ 'succeeded', 'failed', 'cancelled' ].includes( j.status ) ) return j;
		await new Promise( ( r ) => setTimeout( r, 250 ) );

	}

}

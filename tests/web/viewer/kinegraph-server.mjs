// A real `kinegraph serve` for the browser tests: own data folder, preset admin token, loopback
// port (startServe); an animation created, built and published through the REST API
// (startKinegraph: make_share.py).
import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, rmSync, existsSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { REPO, PYTHON, HERE } from './fixture.mjs';

const KINEGRAPH = join( REPO, '.venv', 'bin', 'kinegraph' );

function freePort() {

	return new Promise( ( resolve, reject ) => {

		const s = createServer();
		s.once( 'error', reject );
		s.listen( 0, '127.0.0.1', () => {

			const { port } = s.address();
			s.close( () => resolve( port ) );

		} );

	} );

}

/**
 * Start `kinegraph serve` (embedded default: SQLite and a blob folder in a fresh temporary data
 * folder, in-process jobs) and wait until it answers /healthz; { url, admin, close(), log() }.
 */
export async function startServe() {

	if ( ! existsSync( KINEGRAPH ) ) throw new Error( `no ${ KINEGRAPH }: run 'make setup'` );
	const data = mkdtempSync( join( tmpdir(), 'kg-serve-' ) );
	const port = await freePort();
	const url = `http://127.0.0.1:${ port }`;
	const admin = 'adm_' + Math.random().toString( 36 ).slice( 2 ) + Math.random().toString( 36 ).slice( 2 );
	let log = '';
	const proc = spawn( KINEGRAPH, [ 'serve', '--data', data, '--port', String( port ), '--host', '127.0.0.1' ], {
		env: { ...process.env, KINEGRAPH_ADMIN_TOKEN: admin, KINEGRAPH_PUBLIC_BASE_URL: url, KINEGRAPH_JOB_WORKERS: '1' },
		stdio: [ 'ignore', 'pipe', 'pipe' ],
		detached: true, // its own process group: close() ends the job pool with it
	} );
	proc.stdout.on( 'data', ( d ) => ( log += d ) );
	proc.stderr.on( 'data', ( d ) => ( log += d ) );
	const exited = new Promise( ( resolve ) => proc.once( 'exit', resolve ) );
	const close = async () => {

		if ( proc.exitCode === null ) {

			try {

				process.kill( - proc.pid, 'SIGTERM' );

			} catch { /* gone */ }

			const timer = setTimeout( () => {

				try {

					process.kill( - proc.pid, 'SIGKILL' );

				} catch { /* gone */ }

			}, 5000 );
			await exited;
			clearTimeout( timer );

		}

		rmSync( data, { recursive: true, force: true } );

	};

	try {

		const deadline = Date.now() + 60000;
		for ( ;; ) {

			if ( proc.exitCode !== null ) throw new Error( `kinegraph serve exited (${ proc.exitCode }):\n${ log }` );
			try {

				if ( ( await fetch( `${ url }/healthz` ) ).ok ) break;

			} catch { /* not up yet */ }

			if ( Date.now() > deadline ) throw new Error( `kinegraph serve did not answer /healthz within 60 s:\n${ log }` );
			await new Promise( ( r ) => setTimeout( r, 200 ) );

		}

		return { url, admin, close, log: () => log };

	} catch ( err ) {

		await close();
		throw err;

	}

}

/** Start the server and publish an animation; { url, share, close() }. */
export async function startKinegraph( { points = 1500 } = {} ) {

	const server = await startServe();
	try {

		const out = execFileSync( PYTHON, [ join( HERE, 'make_share.py' ), server.url, server.admin, '--points', String( points ) ], { encoding: 'utf8', stdio: [ 'ignore', 'pipe', 'inherit' ] } );
		const share = JSON.parse( out.trim().split( '\n' ).pop() );
		return { ...server, share };

	} catch ( err ) {

		await server.close();
		throw err;

	}

}

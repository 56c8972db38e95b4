// A real `kinegraph serve` for the viewer's browser tests (../kinegraph.mjs: own data folder, one
// job worker, a fresh admin token per server: startServe), and an animation created, built and
// published through the REST API (startKinegraph: make_share.py).
import { execFileSync } from 'node:child_process';
import { join } from 'node:path';
import { PYTHON, HERE } from './fixture.mjs';
import { startServer } from '../kinegraph.mjs';

/** `kinegraph serve` with one job worker and a random admin token: { url, admin, close(), log(), api(), job() }. */
export function startServe() {

	const admin = 'adm_' + Math.random().toString( 36 ).slice( 2 ) + Math.random().toString( 36 ).slice( 2 );
	return startServer( { KINEGRAPH_JOB_WORKERS: '1' }, { token: admin } );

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

// A small stand-in for the kinegraph server's viewer routes, serving packages made by the
// Python encoder: /v/{token} (the viewer app), /v/... (viewer/ files), GET /api/v1/public/{token}
// (404 unknown, 410 revoked) and /api/v1/public/{token}/package/{name}. Binds 127.0.0.1.
import { createServer } from 'node:http';
import { readFile, stat } from 'node:fs/promises';
import { join, extname, normalize } from 'node:path';
import { REPO } from './fixture.mjs';

const VIEWER = join( REPO, 'viewer' );
const TYPES = { '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.css': 'text/css', '.json': 'application/json', '.bin': 'application/octet-stream',
	'.webmanifest': 'application/manifest+json', '.png': 'image/png', '.svg': 'image/svg+xml' };

/**
 * @param {object} shares token -> { dir, name, motions: [{id, name}], revoked }
 * @returns {Promise<{ url: string, close: () => Promise<void>, shares: object }>}
 */
export async function startServer( shares ) {

	const server = createServer( async ( req, res ) => {

		const url = new URL( req.url, 'http://x' );
		const send = ( status, body, type = 'application/json' ) => {

			res.writeHead( status, { 'Content-Type': type, 'Cache-Control': 'no-cache' } );
			res.end( body );

		};

		const file = async ( path ) => {

			try {

				const s = await stat( path );
				if ( ! s.isFile() ) throw new Error( 'not a file' );
				send( 200, await readFile( path ), TYPES[ extname( path ) ] || 'application/octet-stream' );

			} catch {

				send( 404, JSON.stringify( { detail: 'not found' } ) );

			}

		};

		let m;
		if ( ( m = url.pathname.match( /^\/api\/v1\/public\/([^/]+)(\/package\/([A-Za-z0-9_.-]+))?$/ ) ) ) {

			const share = shares[ m[ 1 ] ];
			if ( ! share ) return send( 404, JSON.stringify( { detail: 'unknown share link; ask its author for a new one' } ) );
			if ( share.revoked ) return send( 410, JSON.stringify( { detail: 'this share link was revoked by its author' } ) );
			if ( m[ 3 ] ) return file( join( share.dir, m[ 3 ] ) );
			return send( 200, JSON.stringify( { name: share.name, version_id: share.version || 'v1', motions: share.motions, manifest_url: `/api/v1/public/${ m[ 1 ] }/package/manifest.json` } ) );

		}

		if ( ( m = url.pathname.match( /^\/v\/([A-Za-z0-9_-]{8,64})\/?$/ ) ) ) return file( join( VIEWER, 'index.html' ) );
		if ( url.pathname.startsWith( '/v/' ) ) {

			const rel = normalize( decodeURIComponent( url.pathname.slice( 3 ) ) );
			if ( rel.startsWith( '..' ) ) return send( 404, '{}' );
			return file( join( VIEWER, rel ) );

		}

		send( 404, JSON.stringify( { detail: 'not found' } ) );

	} );
	await new Promise( ( resolve ) => server.listen( 0, '127.0.0.1', resolve ) );
	const { port } = server.address();
	return {
		url: `http://127.0.0.1:${ port }`,
		shares,
		close: () => new Promise( ( resolve ) => {

			server.closeAllConnections();
			server.close( () => resolve() );

		} ),
	};

}

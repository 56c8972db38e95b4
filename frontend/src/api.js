// Api: the kinegraph REST API (backend/docs/wire-format.md, OpenAPI at /docs) with the account token.

import { serverText } from './server-messages.js';

/** An error answer; its message is the server's message in the author's language (code and
 * params, backend/kinegraph/messages.py), `detail` the server's English. */
export class ApiError extends Error {

	constructor( status, detail, code = null, params = null ) {

		super( code ? serverText( { code, params, detail } ) : detail );
		this.status = status;
		this.detail = detail;
		this.code = code;
		this.params = params;

	}

}

export class Api {

	constructor( base = '/api/v1', token = '' ) {

		this.base = base;
		this.token = token;
		this.fetch = ( url, init = {} ) => globalThis.fetch( url, { ...init, headers: { ...( init.headers || {} ), Authorization: `Bearer ${ this.token }` } } );

	}

	async request( method, path, body ) {

		const init = { method, headers: {} };
		if ( body !== undefined ) {

			init.headers[ 'Content-Type' ] = 'application/json';
			init.body = JSON.stringify( body );

		}

		const res = await this.fetch( this.base + path, init );
		if ( ! res.ok ) throw await errorOf( res );
		if ( res.status === 204 ) return null;
		return res.json();

	}

	me() { return this.request( 'GET', '/tokens/me' ); }
	motions() { return this.request( 'GET', '/motions?limit=1000' ).then( ( r ) => r.items ); }
	renameMotion( id, name ) { return this.request( 'PATCH', `/motions/${ id }`, { name } ); }
	/** Turn a skeleton-only motion's synthetic body on (a render_body job, see body_job_id) or off. */
	setSyntheticBody( id, on ) { return this.request( 'PATCH', `/motions/${ id }`, { synthetic_body: on } ); }
	deleteMotion( id ) { return this.request( 'DELETE', `/motions/${ id }` ); }
	frames( id, points ) { return this.request( 'GET', `/motions/${ id }/frames?format=json&points=${ points }` ); }
	presets() { return this.request( 'GET', '/presets' ).then( ( r ) => r.presets ); }
	animations() { return this.request( 'GET', '/animations' ); }
	createAnimation( body ) { return this.request( 'POST', '/animations', body ); }
	changeAnimation( id, body ) { return this.request( 'PATCH', `/animations/${ id }`, body ); }
	deleteAnimation( id ) { return this.request( 'DELETE', `/animations/${ id }` ); }
	build( id ) { return this.request( 'POST', `/animations/${ id }/build` ); }
	graph( id ) { return this.request( 'GET', `/animations/${ id }/graph` ); }
	versions( id ) { return this.request( 'GET', `/animations/${ id }/versions` ); }
	distance( id, a, b, size ) { return this.request( 'GET', `/animations/${ id }/distance?a=${ encodeURIComponent( a ) }&b=${ encodeURIComponent( b ) }&size=${ size }` ); }
	edits( id, body ) { return this.request( 'POST', `/animations/${ id }/edits`, body ); }
	job( id ) { return this.request( 'GET', `/jobs/${ id }` ); }
	jobs( animationId ) { return this.request( 'GET', `/jobs?animation_id=${ animationId }&limit=5` ); }
	shares( animationId ) { return this.request( 'GET', `/shares?animation_id=${ animationId }` ); }
	publish( animationId ) { return this.request( 'POST', '/shares', { animation_id: animationId } ); }
	updateShare( id ) { return this.request( 'POST', `/shares/${ id }/update` ); }
	revokeShare( id ) { return this.request( 'DELETE', `/shares/${ id }` ); }
	agents() { return this.request( 'GET', '/agents' ); }
	command( agentId, body ) { return this.request( 'POST', `/agents/${ agentId }/commands`, body ); }
	commands( agentId ) { return this.request( 'GET', `/agents/${ agentId }/commands` ); }
	capture( id ) { return this.request( 'GET', `/captures/${ id }` ); }
	capturePreview( id ) { return this.request( 'GET', `/captures/${ id }/preview?points=4000` ); }
	packageUrl( id ) { return `${ this.base }/animations/${ id }/package/manifest.json`; }

	/** A blob URL of an authenticated image (the QR code). */
	async imageUrl( path ) {

		const res = await this.fetch( path );
		if ( ! res.ok ) throw await errorOf( res );
		return URL.createObjectURL( await res.blob() );

	}

	/** Upload one file with progress (onProgress(fraction)); resolves to the motions made from it.
	 * options: reader options ({ unit_scale, up, body, time_unit }); empty ones are not sent. */
	upload( file, onProgress, options = {} ) {

		return new Promise( ( resolve, reject ) => {

			const xhr = new XMLHttpRequest();
			const query = new URLSearchParams( Object.entries( options ).filter( ( [ , v ] ) => v !== '' && v != null ) ).toString();
			xhr.open( 'POST', `${ this.base }/motions${ query ? '?' + query : '' }` );
			xhr.setRequestHeader( 'Authorization', `Bearer ${ this.token }` );
			xhr.upload.onprogress = ( e ) => e.lengthComputable && onProgress( e.loaded / e.total );
			xhr.onload = () => {

				let body = null;
				try { body = JSON.parse( xhr.responseText ); } catch { /* not JSON */ }
				if ( xhr.status >= 200 && xhr.status < 300 ) resolve( body );
				else reject( new ApiError( xhr.status, ( body && body.detail && ( typeof body.detail === 'string' ? body.detail : JSON.stringify( body.detail ) ) ) || `HTTP ${ xhr.status }`, body && body.code, body && body.params ) );

			};

			xhr.onerror = () => reject( new ApiError( 0, 'the server could not be reached' ) );
			const form = new FormData();
			form.append( 'file', file, file.name );
			xhr.send( form );

		} );

	}

	/**
	 * Follow a job until it ends: server-sent events (read with fetch, which can send the token),
	 * polling every second when the stream breaks. Calls onUpdate(job) on every change; resolves
	 * to the final job.
	 */
	async followJob( id, onUpdate ) {

		const TERMINAL = [ 'succeeded', 'failed', 'cancelled' ];
		let job = null;
		try {

			const res = await this.fetch( `${ this.base }/jobs/${ id }/events` );
			if ( ! res.ok || ! res.body ) throw new Error( 'no event stream' );
			const reader = res.body.getReader();
			const decoder = new TextDecoder();
			let buf = '';
			for ( ;; ) {

				const { value, done } = await reader.read();
				if ( done ) break;
				buf += decoder.decode( value, { stream: true } );
				let k;
				while ( ( k = buf.indexOf( '\n\n' ) ) >= 0 ) {

					const chunk = buf.slice( 0, k );
					buf = buf.slice( k + 2 );
					const data = chunk.split( '\n' ).filter( ( l ) => l.startsWith( 'data:' ) ).map( ( l ) => l.slice( 5 ) ).join( '\n' );
					if ( ! data || ! chunk.includes( 'event: job' ) ) continue;
					job = JSON.parse( data );
					onUpdate( job );

				}

				if ( job && TERMINAL.includes( job.status ) ) return job;

			}

		} catch { /* fall back to polling */ }

		for ( ;; ) {

			job = await this.job( id );
			onUpdate( job );
			if ( TERMINAL.includes( job.status ) ) return job;
			await new Promise( ( r ) => setTimeout( r, 1000 ) );

		}

	}

}

async function errorOf( res ) {

	let detail = `HTTP ${ res.status }`;
	let code = null;
	let params = null;
	try {

		const body = await res.json();
		if ( body && body.detail ) detail = typeof body.detail === 'string' ? body.detail : JSON.stringify( body.detail );
		if ( body && body.code ) ( { code, params } = body );

	} catch { /* not JSON */ }

	return new ApiError( res.status, detail, code, params );

}

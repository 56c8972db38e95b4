// DownloadPanel: export the current version (BVH, GLB, PLY frames, MP4, GIF) as a background job
// with its progress shown, then save the file (backend/docs/exports.md).

import { $, el } from './dom.js';
import { t } from './i18n.js';

export const EXPORT_FORMATS = [ 'glb', 'bvh', 'mp4', 'gif', 'webp', 'ply' ];

export class DownloadPanel {

	constructor( editor ) {

		this.editor = editor;
		this.busy = false;
		$( 'download-button' ).addEventListener( 'click', () => this.start() );
		editor.signals.animationLoaded.add( () => this.refresh() );

	}

	/** The choices of "what": the whole graph / a tour, each motion as stored, each loop as played. */
	choices() {

		const graph = this.editor.graph;
		const out = [ { value: 'all', label: t( 'exportAll' ) } ];
		if ( ! graph ) return out;
		for ( const m of graph.motions ) {

			out.push( { value: 'motion:' + m.id, label: t( 'exportMotion', m.name || m.id ) } );
			if ( m.loop ) out.push( { value: 'route:' + m.id, label: t( 'exportLoop', m.name || m.id ) } );

		}

		return out;

	}

	async refresh() {

		const { editor } = this;
		$( 'download-button' ).disabled = ! editor.graph || this.busy;
		const what = $( 'download-what' );
		const keep = what.value;
		what.textContent = '';
		for ( const c of this.choices() ) what.append( el( 'option', { value: c.value }, c.label ) );
		if ( [ ...what.options ].some( ( o ) => o.value === keep ) ) what.value = keep;
		if ( ! editor.animation || ! editor.graph ) return;
		try {

			const list = await editor.api.request( 'GET', `/animations/${ editor.animation.id }/exports?limit=10` );
			this.render( list );

		} catch ( err ) {

			editor.signals.message.dispatch( err.message, 'error' );

		}

	}

	body() {

		const format = $( 'download-format' ).value;
		const what = $( 'download-what' ).value;
		const body = { format };
		if ( what.startsWith( 'motion:' ) ) body.motion = what.slice( 7 );
		else if ( what.startsWith( 'route:' ) ) body.route = [ what.slice( 6 ) ];
		return body;

	}

	async start() {

		const { editor } = this;
		if ( ! editor.animation ) return;
		this.busy = true;
		$( 'download-button' ).disabled = true;
		const status = $( 'download-status' );
		try {

			const ex = await editor.api.request( 'POST', `/animations/${ editor.animation.id }/exports`, this.body() );
			status.textContent = t( 'exportQueued' );
			const job = await editor.api.followJob( ex.id, ( j ) => {

				status.textContent = j.status === 'running' ? t( 'exportRunning', j.stage, j.fraction ) : t( 'exportQueued' );

			} );
			if ( job.status !== 'succeeded' ) throw new Error( job.error || job.status );
			const done = await editor.api.request( 'GET', `/animations/${ editor.animation.id }/exports/${ ex.id }` );
			status.textContent = t( 'exportDone', done.files.join( ', ' ) );
			await this.save( done );

		} catch ( err ) {

			status.textContent = '';
			editor.signals.message.dispatch( err.message, 'error' );

		} finally {

			this.busy = false;
			await this.refresh();

		}

	}

	/** Fetch a file of a finished export with the token and hand it to the browser to save. */
	async save( ex, file ) {

		const url = ex.download + ( file ? `?file=${ encodeURIComponent( file ) }` : '' );
		const res = await this.editor.api.fetch( url );
		if ( ! res.ok ) throw new Error( `HTTP ${ res.status }` );
		const href = URL.createObjectURL( await res.blob() );
		const a = el( 'a', { href, download: file || ex.files.find( ( f ) => url.includes( f ) ) || disposition( res ) || 'export' } );
		document.body.append( a );
		a.click();
		a.remove();
		setTimeout( () => URL.revokeObjectURL( href ), 60000 );

	}

	render( list ) {

		const ul = $( 'download-list' );
		ul.textContent = '';
		for ( const ex of list ) {

			const what = ex.motion || ( ex.route ? ex.route.join( ' → ' ) : t( 'exportAll' ) );
			const li = el( 'li', { dataset: { id: ex.id, status: ex.status } }, `${ ex.format.toUpperCase() } · ${ what } · ` );
			if ( ex.status === 'succeeded' ) {

				for ( const f of ex.files ) li.append( el( 'button', { type: 'button', className: 'file', onclick: () => this.save( ex, f ).catch( ( e ) => this.editor.signals.message.dispatch( e.message, 'error' ) ) }, f ) );

			} else {

				li.append( el( 'span', {}, ex.status === 'failed' ? t( 'exportFailed', ex.error || '' ) : ex.status ) );

			}

			ul.append( li );

		}

	}

}

function disposition( res ) {

	const m = /filename="?([^";]+)"?/.exec( res.headers.get( 'content-disposition' ) || '' );
	return m ? m[ 1 ] : '';

}

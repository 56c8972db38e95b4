// LibraryPanel: upload recordings (with progress), list, rename, delete and play motions in 3D.

import { $, el } from './dom.js';
import { t } from './i18n.js';
import { parseNpz } from './npz.js';
import { jobErrorText } from './server-messages.js';

const MAX_CLOUD_POINTS = 2e6; // points fetched at most for playback; longer clouds play their first frames (download size)

/** " — cm (inferred), z up (inferred), 1.74 m" from an upload's `reading`; "" when nothing was decided. */
export function describeReading( r ) {

	if ( ! r || ( r.unit === undefined && r.up_axis === undefined && r.body_id === undefined ) ) return '';
	const how = ( by ) => ( by && by.startsWith( 'option' ) ? t( 'readGiven' ) : by === 'skeleton' ? t( 'readInferred' ) : t( 'readFormat' ) );
	const parts = [];
	if ( r.unit !== undefined ) parts.push( `${ r.unit === 'given' ? r.unit_scale + ' m/unit' : r.unit } (${ how( r.unit_by ) })` );
	if ( r.up_axis !== undefined ) parts.push( t( 'readUp', r.up_axis, how( r.up_by ) ) );
	if ( r.height_m !== undefined ) parts.push( `${ r.height_m.toFixed( 2 ) } m` );
	if ( r.body_id !== undefined ) parts.push( t( 'readBody', r.body_index, r.bodies ) );
	if ( r.warning ) parts.push( r.warning );
	return ' — ' + parts.join( ', ' );

}

export class LibraryPanel {

	constructor( editor ) {

		this.editor = editor;
		this.view = null; // MotionView, made on first play (three.js and the viewer's modules load then)
		this.playing = null;
		$( 'upload-input' ).addEventListener( 'change', ( e ) => this.upload( [ ...e.target.files ] ).finally( () => ( e.target.value = '' ) ) );
		editor.signals.motionsChanged.add( () => this.render() );

	}

	async refresh() {

		this.editor.motions = await this.editor.api.motions();
		this.editor.signals.motionsChanged.dispatch( this.editor.motions );

	}

	async upload( files ) {

		const list = $( 'uploads' );
		const options = { unit_scale: $( 'opt-unit' ).value, up: $( 'opt-up' ).value, body: $( 'opt-body' ).value,
			synthetic_body: $( 'opt-synthetic-body' ).checked ? '' : 'false' }; // checked: the server's default (on unless its site turned it off)
		const bodies = [];
		let added = 0;
		for ( const file of files ) {

			const bar = el( 'progress', { max: 1, value: 0 } );
			const status = el( 'span' );
			const li = el( 'li', {}, el( 'span', {}, t( 'uploading', file.name ) ), bar, status );
			list.append( li );
			try {

				const motions = await this.editor.api.upload( file, ( f ) => ( bar.value = f ), options );
				bar.value = 1;
				added += motions.length;
				status.textContent = motions.map( ( m ) => `${ m.name } (${ m.frames })${ describeReading( m.reading ) }` ).join( ', ' );
				li.classList.add( 'done' );
				for ( const m of motions ) if ( m.body_job_id ) bodies.push( this.followBody( m, li ) );

			} catch ( err ) {

				status.textContent = err.message;
				status.className = 'error';

			}

		}

		this.editor.signals.message.dispatch( t( 'uploaded', added ), 'info' );
		await this.refresh();
		await Promise.all( bodies );

	}

	/** Show the progress of motion m's synthetic body in list item li (a line of its own); refresh the table when it ends. */
	async followBody( m, li ) {

		const line = el( 'span', { className: 'body-status', dataset: { motion: m.id } }, `${ m.name } — ${ t( 'bodyQueued' ) }` );
		li.append( line );
		try {

			const job = await this.editor.api.followJob( m.body_job_id, ( j ) => {

				line.textContent = `${ m.name } — ${ j.status === 'queued' ? t( 'bodyQueued' ) : t( 'bodyRendering', j.fraction ) }`;

			} );
			line.textContent = `${ m.name } — ${ job.status === 'succeeded' ? t( 'bodyDone' ) : t( 'bodyFailed', jobErrorText( job ) ) }`;
			line.classList.add( job.status === 'succeeded' ? 'done' : 'error' );

		} catch ( err ) {

			line.textContent = `${ m.name } — ${ t( 'bodyFailed', err.message ) }`;
			line.classList.add( 'error' );

		}

		await this.refresh();

	}

	render() {

		const body = $( 'motion-table' ).tBodies[ 0 ];
		body.textContent = '';
		if ( ! this.editor.motions.length ) body.append( el( 'tr', {}, el( 'td', { colSpan: 7, className: 'hint' }, t( 'noMotions' ) ) ) );
		for ( const m of this.editor.motions ) {

			const actions = el( 'td', { className: 'actions' },
				el( 'button', { type: 'button', onclick: () => this.play( m ) }, t( 'play' ) ),
				el( 'button', { type: 'button', onclick: () => this.rename( m ) }, t( 'rename' ) ),
				m.cloud === 'synthetic' ? el( 'button', { type: 'button', className: 'body-off', onclick: () => this.setBody( m, false ) }, t( 'removeBody' ) )
					: m.cloud === 'none' ? el( 'button', { type: 'button', className: 'body-on', onclick: () => this.setBody( m, true ) }, t( 'addBody' ) ) : '',
				el( 'button', { type: 'button', onclick: () => this.remove( m ) }, t( 'delete' ) ) );
			body.append( el( 'tr', { dataset: { id: m.id } }, el( 'td', {}, m.name ), el( 'td', {}, String( m.frames ) ), el( 'td', {}, String( m.fps ) ),
				el( 'td', {}, `${ m.joints } (${ m.joint_set })` ), el( 'td', {}, m.points ? m.points.toLocaleString() + ( m.cloud === 'synthetic' ? ` (${ t( 'cloudSynthetic' ) })` : '' ) : '–' ), el( 'td', { className: 'hint' }, m.source ), actions ) );

		}

	}

	async play( m ) {

		const { editor } = this;
		try {

			if ( ! this.view ) {

				const { MotionView } = await import( './motion-view.js' );
				this.view = new MotionView( $( 'motion-canvas' ) );
				this.view.onFrame = ( f ) => ( $( 'motion-caption' ).textContent = `${ this.playing.name } · ${ f + 1 } / ${ this.view.frames }${ this.view.frames < this.playing.frames ? ` (${ t( 'firstFrames', this.playing.frames ) })` : '' }` );

			}

			this.view.stop();
			// the whole motion with its cloud, or only the first frames when the cloud is large
			const stop = m.points > MAX_CLOUD_POINTS ? Math.max( 1, Math.floor( m.frames * MAX_CLOUD_POINTS / m.points ) ) : m.frames;
			const res = await editor.api.fetch( `${ editor.api.base }/motions/${ m.id }/frames?format=npz&points=${ m.points > 0 }&stop=${ stop }` );
			if ( ! res.ok ) throw new Error( `HTTP ${ res.status }` );
			const arrays = parseNpz( await res.arrayBuffer() );
			this.playing = m;
			this.view.setMotion( arrays, m.fps, false, { id: m.id, name: m.name } );
			this.view.play();
			$( 'motion-canvas' ).dataset.motion = m.id;

		} catch ( err ) {

			editor.signals.message.dispatch( err.message, 'error' );

		}

	}

	async setBody( m, on ) {

		try {

			const after = await this.editor.api.setSyntheticBody( m.id, on );
			await this.refresh();
			if ( on && after.body_job_id ) await this.followBody( after, $( 'uploads' ).appendChild( el( 'li' ) ) );

		} catch ( err ) {

			this.editor.signals.message.dispatch( err.message, 'error' );

		}

	}

	async rename( m ) {

		const name = prompt( t( 'rename' ), m.name );
		if ( ! name || name === m.name ) return;
		try {

			await this.editor.api.renameMotion( m.id, name );
			await this.refresh();

		} catch ( err ) {

			this.editor.signals.message.dispatch( err.message, 'error' );

		}

	}

	async remove( m ) {

		if ( ! confirm( t( 'confirmDelete', m.name ) ) ) return;
		try {

			await this.editor.api.deleteMotion( m.id );
			await this.refresh();

		} catch ( err ) {

			this.editor.signals.message.dispatch( err.message, 'error' );

		}

	}

}

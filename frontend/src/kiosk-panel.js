// KioskPanel: record new takes through a connected capture agent (kiosk mode of
// backend/docs/wire-format.md): pick an agent, name the take, start and stop it, watch the newest
// frame live while it uploads; the finished take appears in the library.

import { $, el } from './dom.js';
import { t } from './i18n.js';

const AGENTS_EVERY_MS = 1500; // agent list refresh while signed in
const LIVE_EVERY_MS = 500; // live preview refresh while a take is recording
const STORED_WAIT_MS = 60000; // how long to wait for a stopped take to become a motion

export class KioskPanel {

	constructor( editor, library ) {

		this.editor = editor;
		this.library = library;
		this.agents = [];
		this.pending = null; // { id, action, name } of the last command sent
		this.capture = null; // { id, name } of the take being recorded
		this.view = null;
		this.timers = [];
		$( 'take-start' ).addEventListener( 'click', () => this.send( 'start' ) );
		$( 'take-stop' ).addEventListener( 'click', () => this.send( 'stop' ) );
		editor.signals.signedIn.add( () => this.start() );

	}

	start() {

		this.refresh();
		this.timers.push( setInterval( () => this.refresh(), AGENTS_EVERY_MS ) );
		this.timers.push( setInterval( () => this.live(), LIVE_EVERY_MS ) );

	}

	get agent() {

		return this.agents.find( ( a ) => a.id === $( 'agent-select' ).value ) || null;

	}

	async refresh() {

		const { api } = this.editor;
		try {

			this.agents = await api.agents();

		} catch {

			return; // the next refresh tries again

		}

		const sel = $( 'agent-select' );
		const keep = sel.value;
		sel.textContent = '';
		if ( ! this.agents.length ) sel.append( el( 'option', { value: '' }, t( 'noAgents' ) ) );
		for ( const a of this.agents ) sel.append( el( 'option', { value: a.id }, `${ a.name } (${ a.online ? t( 'online' ) : t( 'offline' ) })` ) );
		if ( this.agents.some( ( a ) => a.id === keep ) ) sel.value = keep;
		const a = this.agent;
		$( 'agent-state' ).textContent = a ? `${ a.online ? t( 'online' ) : t( 'offline' ) } · ${ a.state }` : '';
		$( 'agent-state' ).dataset.state = a ? a.state : '';
		$( 'take-start' ).disabled = ! a || ! a.online || a.state === 'recording';
		$( 'take-stop' ).disabled = ! a || ! a.online || a.state !== 'recording';
		// a take started elsewhere (at the kiosk itself) is shown too
		if ( a && a.state === 'recording' && a.info && a.info.capture_id && ! this.capture ) this.capture = { id: a.info.capture_id, name: a.info.take || a.info.name || '' };
		if ( this.pending ) await this.checkPending( a );

	}

	async send( action ) {

		const { editor } = this;
		const a = this.agent;
		if ( ! a ) return;
		const name = $( 'take-name' ).value.trim();
		try {

			const body = action === 'start' ? { action, name } : { action };
			const cmd = await editor.api.command( a.id, body );
			this.pending = { id: cmd.id, action, name, agent: a.id };
			$( 'take-status' ).textContent = t( 'commandSent', action );

		} catch ( err ) {

			editor.signals.message.dispatch( err.message, 'error' );

		}

	}

	async checkPending( a ) {

		const p = this.pending;
		if ( ! a || a.id !== p.agent ) return;
		const cmd = ( await this.editor.api.commands( a.id ) ).find( ( c ) => c.id === p.id );
		if ( ! cmd || ( cmd.status !== 'done' && cmd.status !== 'failed' ) ) return;
		this.pending = null;
		const res = cmd.result || {};
		if ( cmd.status === 'failed' ) {

			$( 'take-status' ).textContent = t( 'commandFailed', p.action, res.error || '' );
			return;

		}

		$( 'take-status' ).textContent = t( 'commandDone', p.action );
		if ( p.action === 'start' && res.capture_id ) this.capture = { id: res.capture_id, name: p.name };
		if ( p.action === 'stop' ) {

			const cap = this.capture || ( res.capture_id ? { id: res.capture_id, name: '' } : null );
			this.capture = null;
			if ( cap ) this.waitStored( cap );

		}

	}

	async live() {

		const cap = this.capture;
		if ( ! cap ) return;
		try {

			const p = await this.editor.api.capturePreview( cap.id );
			if ( this.capture !== cap ) return;
			$( 'take-status' ).textContent = t( 'recording', cap.name || p.capture.name, p.capture.frames );
			$( 'live-canvas' ).dataset.frames = String( p.capture.frames );
			if ( ! p.joints ) return;
			if ( ! this.view ) {

				const { MotionView } = await import( './motion-view.js' );
				this.view = new MotionView( $( 'live-canvas' ) );

			}

			this.view.setLive( p.joints, p.points, { valid: p.valid !== false, jointSet: p.joint_set } );

		} catch { /* the next refresh tries again */ }

	}

	async waitStored( cap ) {

		const t0 = Date.now();
		while ( Date.now() - t0 < STORED_WAIT_MS ) {

			try {

				const c = await this.editor.api.capture( cap.id );
				if ( c.motion_id ) {

					await this.library.refresh();
					$( 'take-status' ).textContent = t( 'takeStored', c.name );
					return;

				}

			} catch { /* try again */ }

			await new Promise( ( r ) => setTimeout( r, 1000 ) );

		}

	}

}

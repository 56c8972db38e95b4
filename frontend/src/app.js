// The editor app: sign-in, tabs, and the panels wired to one Editor hub.

import { Api } from './api.js';
import { Editor } from './editor.js';
import { LANG, t } from './i18n.js';
import { $ } from './dom.js';
import { LibraryPanel } from './library-panel.js';
import { KioskPanel } from './kiosk-panel.js';
import { AnimationsPanel } from './animations-panel.js';
import { InspectPanel } from './inspect-panel.js';
import { EditFields } from './edit-fields.js';
import { PublishPanel } from './publish-panel.js';
import { DownloadPanel } from './download-panel.js';
import { GraphView } from './graph-view.js';
import { HeatmapView } from './heatmap-view.js';
import { TimelineView } from './timeline-view.js';
import { SplicePreview } from './splice-preview.js';
import { AnimationPreview } from './animation-preview.js';

const TOKEN_KEY = 'kinegraph.token';

class App {

	constructor() {

		document.documentElement.lang = LANG;
		for ( const e of document.querySelectorAll( '[data-t]' ) ) e.textContent = t( e.dataset.t );
		document.title = t( 'title' );
		this.api = new Api();
		const editor = this.editor = new Editor( this.api );
		this.library = new LibraryPanel( editor );
		this.kiosk = new KioskPanel( editor, this.library );
		this.animations = new AnimationsPanel( editor, this );
		this.inspect = new InspectPanel( editor, this );
		this.editFields = new EditFields( editor );
		this.publish = new PublishPanel( editor );
		this.download = new DownloadPanel( editor );
		this.graphView = new GraphView( editor, $( 'graph-view' ) );
		this.heatmap = new HeatmapView( editor, $( 'heatmap' ), $( 'heatmap-caption' ), $( 'click-mode' ) );
		this.timeline = new TimelineView( editor, $( 'timelines' ) );
		this.preview = new SplicePreview( editor, $( 'preview-before' ), $( 'preview-after' ), $( 'preview-caption' ) );
		this.player = new AnimationPreview( editor, $( 'player-canvas' ), $( 'player-motions' ), $( 'player-status' ) );
		editor.signals.message.add( ( text, kind ) => {

			$( 'message' ).textContent = kind === 'error' ? t( 'error', text ) : text;
			$( 'message' ).className = kind;

		} );
		for ( const b of document.querySelectorAll( '#tabs button' ) ) b.addEventListener( 'click', () => this.tab( b.dataset.tab ) );
		$( 'sign-in-form' ).addEventListener( 'submit', ( e ) => {

			e.preventDefault();
			this.signIn( $( 'token' ).value.trim() );

		} );
		$( 'sign-out' ).addEventListener( 'click', () => {

			localStorage.removeItem( TOKEN_KEY );
			location.reload();

		} );
		document.addEventListener( 'keydown', ( e ) => {

			if ( ! ( e.ctrlKey || e.metaKey ) || e.target.tagName === 'INPUT' ) return;
			if ( e.key === 'z' && ! e.shiftKey ) editor.undo();
			else if ( e.key === 'y' || ( e.key === 'z' && e.shiftKey ) || e.key === 'Z' ) editor.redo();
			else return;
			e.preventDefault();

		} );
		const saved = localStorage.getItem( TOKEN_KEY );
		if ( saved ) this.signIn( saved, true );

	}

	async signIn( token, quiet = false ) {

		this.api.token = token;
		try {

			await this.api.me();

		} catch ( err ) {

			if ( ! quiet ) $( 'sign-in-error' ).textContent = t( 'badToken', err.message );
			localStorage.removeItem( TOKEN_KEY );
			return;

		}

		localStorage.setItem( TOKEN_KEY, token );
		$( 'sign-in' ).hidden = true;
		$( 'tabs' ).hidden = false;
		$( 'sign-out' ).hidden = false;
		this.tab( 'library' );
		this.editor.signals.signedIn.dispatch();
		await Promise.all( [ this.library.refresh(), this.animations.refresh() ] );

	}

	tab( name ) {

		for ( const b of document.querySelectorAll( '#tabs button' ) ) b.setAttribute( 'aria-selected', String( b.dataset.tab === name ) );
		for ( const id of [ 'library', 'animations', 'inspect', 'publish' ] ) $( id ).hidden = id !== name;
		document.body.dataset.tab = name;
		if ( name === 'inspect' ) {

			// cytoscape and the timelines measure their containers: draw again once visible
			if ( this.graphView.cy ) this.graphView.cy.resize().fit( undefined, 20 );
			this.timeline.drawAll();

		}

	}

	/** Open an animation's current graph for inspection (and switch to that tab). */
	async open( animationId, switchTab = true ) {

		const { editor, api } = this;
		try {

			const anims = await api.animations();
			editor.animations = anims;
			editor.signals.animationsChanged.dispatch( anims );
			const anim = anims.find( ( a ) => a.id === animationId );
			const graph = await api.graph( animationId );
			if ( switchTab ) this.tab( 'inspect' );
			editor.setGraph( anim, graph );
			document.body.dataset.version = anim.current_version_id;

		} catch ( err ) {

			editor.signals.message.dispatch( err.message, 'error' );

		}

	}

}

globalThis.kinegraphEditor = new App();

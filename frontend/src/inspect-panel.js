// InspectPanel: the correction toolbar (undo, redo, recompute, remove), the heat map's motion
// pair, the selected edge's figures (kind, cost, blend, where it leaves and lands), quality
// figures per edge and per motion pair (both switch latencies, bridges), graph health and the
// buttons' names.

import { serverText } from './server-messages.js';
import { $, el } from './dom.js';
import { t } from './i18n.js';
import { RemoveTransitionCommand, RenameMotionCommand, SetLoopCommand } from './commands.js';
import { bridgeKind, builtTransition, transitionKey } from './graph-view.js';

export class InspectPanel {

	constructor( editor, app ) {

		this.editor = editor;
		this.app = app;
		$( 'undo' ).addEventListener( 'click', () => editor.undo() );
		$( 'redo' ).addEventListener( 'click', () => editor.redo() );
		$( 'apply' ).addEventListener( 'click', () => this.apply() );
		$( 'remove-transition' ).addEventListener( 'click', () => {

			if ( editor.selected >= 0 ) editor.execute( new RemoveTransitionCommand( editor, editor.selected ) );

		} );
		for ( const id of [ 'pair-a', 'pair-b' ] ) $( id ).addEventListener( 'change', () => editor.setPair( $( 'pair-a' ).value, $( 'pair-b' ).value ) );
		editor.signals.animationLoaded.add( () => this.loaded() );
		editor.signals.draftChanged.add( () => this.update() );
		editor.signals.selectionChanged.add( () => this.update() );

	}

	loaded() {

		const { editor } = this;
		const has = !! editor.graph;
		$( 'inspect-empty' ).hidden = has;
		$( 'inspect-body' ).hidden = ! has;
		if ( ! has ) return;
		$( 'inspect-title' ).textContent = editor.animation.name;
		for ( const id of [ 'pair-a', 'pair-b' ] ) {

			const s = $( id );
			s.textContent = '';
			for ( const m of editor.graph.motions ) s.append( el( 'option', { value: m.id }, `${ m.id } ${ m.name }` ) );

		}

		$( 'pair-a' ).value = editor.pair[ 0 ];
		$( 'pair-b' ).value = editor.pair[ 1 ];
		this.renderHealth();
		this.renderNames();
		this.update();

	}

	update() {

		const { editor } = this;
		if ( ! editor.draft ) return;
		$( 'undo' ).disabled = ! editor.history.canUndo;
		$( 'redo' ).disabled = ! editor.history.canRedo;
		const n = editor.pendingChanges;
		$( 'apply' ).textContent = t( 'apply', n );
		$( 'apply' ).disabled = n === 0;
		const sel = editor.selected >= 0 ? editor.draft.transitions[ editor.selected ] : null;
		$( 'selection' ).textContent = sel ? t( 'selected', sel ) : editor.selectedLoop ? t( 'selectedLoop', editor.selectedLoop, editor.draft.loops[ editor.selectedLoop ] ) : t( 'nothingSelected' );
		$( 'selection' ).dataset.transition = sel ? JSON.stringify( sel ) : '';
		$( 'remove-transition' ).disabled = ! sel;
		// show the selected transition's pair in the heat map
		const want = sel ? [ sel.from, sel.to ] : editor.selectedLoop ? [ editor.selectedLoop, editor.selectedLoop ] : null;
		if ( want && ( editor.pair[ 0 ] !== want[ 0 ] || editor.pair[ 1 ] !== want[ 1 ] ) ) {

			$( 'pair-a' ).value = want[ 0 ];
			$( 'pair-b' ).value = want[ 1 ];
			editor.setPair( want[ 0 ], want[ 1 ] );

		}

		this.renderQuality();
		this.renderEdge();
		for ( const input of $( 'names' ).querySelectorAll( 'input' ) ) {

			if ( document.activeElement !== input ) input.value = editor.draft.names[ input.dataset.motion ];

		}

		for ( const span of $( 'names' ).querySelectorAll( '.loop-label' ) ) span.textContent = t( 'loopLabel', editor.draft.loops[ span.dataset.motion ] );
		for ( const b of $( 'names' ).querySelectorAll( '.remove-loop' ) ) b.disabled = ! editor.draft.loops[ b.dataset.motion ];

	}

	renderQuality() {

		const { editor } = this;
		const g = editor.graph;
		const q = g.quality || {};
		const box = $( 'quality' );
		box.textContent = '';
		const sj = q.seam_jerk || {};
		box.append( el( 'p', {}, `${ t( 'reachability' ) } ${ pct( q.reachability ) } · ${ t( 'seamJerk' ) } ${ f2( sj.before_median ) } → ${ f2( sj.after_median ) } (max ${ f2( sj.before_max ) } → ${ f2( sj.after_max ) })` ) );
		// the headline figures: both switch latencies (graph.json quality), one-shot taps apart, bridges
		const figures = el( 'ul', { className: 'figures' } );
		const figure = ( key, text ) => figures.append( el( 'li', { dataset: { figure: key } }, text ) );
		figure( 'latency', t( 'figure', t( 'latencyFirst' ), t( 'medianWorst', f2( q.latency_median_s ), f2( q.latency_worst_s ) ) ) );
		if ( 'loop_latency_median_s' in q ) figure( 'loop-latency', t( 'figure', t( 'latencyLoop' ), t( 'medianWorst', f2( q.loop_latency_median_s ), f2( q.loop_latency_worst_s ) ) ) );
		if ( typeof q.oneshot_latency_median_s === 'number' ) figure( 'oneshot-latency', t( 'figure', t( 'latencyOneshot' ), t( 'medianWorst', f2( q.oneshot_latency_median_s ), f2( q.oneshot_latency_worst_s ) ) ) );
		const bridges = g.transitions.filter( ( e ) => bridgeKind( e ) );
		const joins = bridges.filter( ( e ) => bridgeKind( e ) === 'join' ).length;
		const between = g.transitions.filter( ( e ) => e.from !== e.to ).length; // skips stay in their motion
		figure( 'bridges', bridges.length ? `${ t( 'bridgesCount', bridges.length, between, joins, bridges.length - joins ) } · ${ t( 'bridgesJerk', f2( sj.bridges_after_max ) ) }` : t( 'bridgesNone' ) );
		figures.lastChild.dataset.bridges = String( bridges.length );
		figures.lastChild.dataset.transitions = String( g.transitions.length );
		box.append( figures );

		const table = el( 'table', { className: 'quality' }, el( 'thead', {}, el( 'tr', {}, ...[ '', 'from', 'to', t( 'cost' ), t( 'costPerJoint' ), t( 'blend' ), t( 'seamJerk' ) ].map( ( h ) => el( 'th', {}, h ) ) ) ) );
		const body = el( 'tbody' );
		for ( const m of g.motions ) {

			if ( ! m.loop ) continue;
			const lq = m.loop.quality || {};
			const perJoint = m.joints && m.joints.length ? m.loop.cost / m.joints.length : null;
			body.append( el( 'tr', { className: m.id === editor.selectedLoop ? 'selected' : '', dataset: { loop: m.id }, onclick: () => editor.selectLoop( m.id ) }, el( 'td', {}, 'loop' ), el( 'td', {}, `${ m.id } ${ m.loop.end }` ), el( 'td', {}, `${ m.id } ${ m.loop.start }` ), el( 'td', {}, f2( m.loop.cost ) ), el( 'td', {}, f3( perJoint ) ), el( 'td', {}, blend( m.loop.n, g.fps ) ), el( 'td', {}, `${ f2( lq.seam_jerk_before ) } → ${ f2( lq.seam_jerk_after ) }` ) ) );

		}

		editor.draft.transitions.forEach( ( tr, i ) => {

			const built = builtTransition( g, tr );
			const e = built ? built.edge : null;
			const tq = e ? e.quality || {} : {};
			const kind = bridgeKind( e );
			const first = el( 'td', {}, `t${ i }` );
			if ( kind ) first.append( el( 'span', { className: `badge ${ kind }`, title: t( 'bridgeMeans', kind ) }, t( 'bridge', kind ) ) );
			else if ( tr.from === tr.to ) first.append( el( 'span', { className: 'badge skip', title: t( 'edgeSkip' ) }, t( 'skip' ) ) );
			const row = el( 'tr', { className: [ i === editor.selected ? 'selected' : '', kind ? `bridge ${ kind }` : '' ].join( ' ' ).trim(), dataset: { index: String( i ), bridge: kind || '' }, onclick: () => editor.select( i ) },
				first, el( 'td', {}, `${ tr.from } ${ tr.from_frame }` ), el( 'td', {}, `${ tr.to } ${ tr.to_frame }` ),
				el( 'td', {}, e ? f2( e.cost ) : 'new' ), el( 'td', {}, e ? f3( e.cost_per_joint ) : '–' ), el( 'td', {}, e ? blend( e.n, g.fps ) : '–' ),
				el( 'td', {}, e ? `${ f2( tq.seam_jerk_before ) } → ${ f2( tq.seam_jerk_after ) }` : '–' ) );
			body.append( row );

		} );
		table.append( body );
		// focusable, so the keyboard scrolls it too
		box.append( el( 'div', { style: 'max-height: 18em; overflow: auto', tabIndex: 0, role: 'region', 'aria-label': t( 'quality' ) }, table ) );
		if ( ( q.latency || [] ).length ) {

			// per ordered pair: until the first frame of `to`, until its loop, and the median tap's route
			const lt = el( 'table', { className: 'quality latency' }, el( 'thead', {}, el( 'tr', {}, ...[ 'from', 'to', t( 'toFirstFrame' ), t( 'toLoop' ), t( 'via' ) ].map( ( h ) => el( 'th', {}, h ) ) ) ) );
			const lb = el( 'tbody' );
			for ( const l of q.latency ) {

				const share = typeof l.reachable_share === 'number' && l.reachable_share < 1 ? ` (${ pct( l.reachable_share ) })` : '';
				lb.append( el( 'tr', { dataset: { from: l.from, to: l.to } }, el( 'td', {}, l.from ), el( 'td', {}, l.to ),
					el( 'td', {}, seconds( l.median_s, l.worst_s ) + share ), el( 'td', {}, seconds( l.loop_median_s, l.loop_worst_s ) ),
					el( 'td', {}, l.via && l.via.length ? l.via.join( ' → ' ) : '–' ) ) );

			}

			lt.append( lb );
			box.append( el( 'details', {}, el( 'summary', {}, t( 'latencyPairs' ) ), lt ) );

		}

	}

	/** The selected transition's or loop's figures: kind (bridge: join or shortcut), cost, blend, where it leaves and lands. */
	renderEdge() {

		const { editor } = this;
		const g = editor.graph;
		const box = $( 'edge-info' );
		if ( ! box ) return;
		box.textContent = '';
		const rows = [];
		let kind = '';
		const sel = editor.selected >= 0 ? editor.draft.transitions[ editor.selected ] : null;
		if ( sel ) {

			const built = builtTransition( g, sel );
			if ( ! built ) {

				kind = 'new';
				rows.push( [ t( 'kind' ), t( 'edgeTransition' ) ], [ '', t( 'newEdge' ) ] );

			} else {

				const e = built.edge;
				const bk = bridgeKind( e );
				kind = bk || 'transition';
				const q = e.quality || {};
				rows.push(
					[ t( 'kind' ), bk ? `${ t( 'bridge', bk ) }: ${ t( 'bridgeMeans', bk ) }` : e.from === e.to ? t( 'edgeSkip' ) : t( 'edgeTransition' ) ],
					[ t( 'cost' ), `${ f3( e.cost ) } m · ${ t( 'perJoint', f3( e.cost_per_joint ) ) }` ],
					[ t( 'blend' ), blend( e.n, g.fps, true ) ],
					[ t( 'leaves' ), t( 'placeAt', t( 'place', e.leaves ), e.from, e.from_frame ) ],
					[ t( 'lands' ), t( 'placeAt', t( 'place', e.lands ), e.to, e.to_frame ) ],
					[ t( 'alignment' ), alignment( e.alignment ) ],
					[ t( 'seamJerk' ), `${ f2( q.seam_jerk_before ) } → ${ f2( q.seam_jerk_after ) }` ],
				);

			}

		} else if ( editor.selectedLoop ) {

			const m = g.motions.find( ( x ) => x.id === editor.selectedLoop );
			const loop = editor.draft.loops[ editor.selectedLoop ];
			kind = 'loop';
			if ( ! m || ! m.loop || ! loop || m.loop.start !== loop.start || m.loop.end !== loop.end ) {

				kind = 'new';
				rows.push( [ t( 'kind' ), t( 'edgeLoop' ) ], [ '', loop ? t( 'newEdge' ) : t( 'loopLabel', null ) ] );

			} else {

				const q = m.loop.quality || {};
				rows.push(
					[ t( 'kind' ), t( 'edgeLoop' ) ],
					[ t( 'cost' ), `${ f3( m.loop.cost ) } m${ m.joints && m.joints.length ? ` · ${ t( 'perJoint', f3( m.loop.cost / m.joints.length ) ) }` : '' }` ],
					[ t( 'blend' ), blend( m.loop.n, g.fps, true ) ],
					[ t( 'alignment' ), alignment( m.loop.alignment ) ],
					[ t( 'seamJerk' ), `${ f2( q.seam_jerk_before ) } → ${ f2( q.seam_jerk_after ) }` ],
				);

			}

		}

		box.dataset.kind = kind;
		for ( const [ k, v ] of rows ) box.append( el( 'dt', {}, k ), el( 'dd', {}, v ) );

	}

	renderHealth() {

		const h = this.editor.graph.health || {};
		const list = $( 'health' );
		list.textContent = '';
		list.append( el( 'li', {}, `${ t( 'reachability' ) } ${ pct( h.reachability ) }` ) );
		// the server's messages (codes) in the author's language; a graph built before they existed: its English warnings
		const warnings = h.messages ? h.messages.map( ( m ) => serverText( m ) ) : h.warnings || [];
		for ( const w of warnings ) list.append( el( 'li', { className: 'warn' }, w ) );
		if ( ! warnings.length ) list.append( el( 'li', {}, t( 'noWarnings' ) ) );
		// the bridges (indices into graph.json transitions), each selecting its transition in the draft
		const bridges = ( h.bridges || [] ).map( ( k ) => this.editor.graph.transitions[ k ] ).filter( Boolean );
		if ( bridges.length ) {

			const li = el( 'li', { className: 'bridges' }, t( 'healthBridges' ) );
			for ( const e of bridges ) {

				const kind = bridgeKind( e );
				li.append( ' ', el( 'button', { type: 'button', className: `link ${ kind }`, title: t( 'bridge', kind ), dataset: { transition: transitionKey( e ) }, onclick: () => {

					const i = this.editor.draft.transitions.findIndex( ( tr ) => transitionKey( tr ) === transitionKey( e ) );
					if ( i >= 0 ) this.editor.select( i );

				} }, `${ e.from } ${ e.from_frame } → ${ e.to } ${ e.to_frame }` ) );

			}

			list.append( li );

		}

	}

	renderNames() {

		const { editor } = this;
		const box = $( 'names' );
		box.textContent = '';
		for ( const m of editor.graph.motions ) {

			const input = el( 'input', { value: editor.draft.names[ m.id ], maxLength: 200, dataset: { motion: m.id } } );
			input.addEventListener( 'input', () => {

				try {

					editor.execute( new RenameMotionCommand( editor, m.id, input.value ) );

				} catch ( err ) {

					editor.signals.message.dispatch( err.message, 'error' );

				}

			} );
			const remove = el( 'button', { type: 'button', className: 'remove-loop', title: t( 'removeLoop' ), dataset: { motion: m.id }, onclick: () => {

				if ( editor.draft.loops[ m.id ] ) editor.execute( new SetLoopCommand( editor, m.id, null ) );

			} }, '⟲×' );
			box.append( el( 'label', {}, el( 'span', {}, m.id ), input, el( 'span', { className: 'loop-label', dataset: { motion: m.id } } ), remove ) );

		}

	}

	/** Send the draft's changes: rename motions, then one edit job that re-splices what changed. */
	async apply() {

		const { editor } = this;
		const edits = editor.draft.editsFor( editor.base );
		if ( ! edits ) return;
		$( 'apply' ).disabled = true;
		try {

			for ( const id of edits.renamed ) {

				const m = editor.libraryMotion( id );
				if ( m ) await editor.api.renameMotion( m.id, editor.draft.names[ id ] );

			}

			const job = await editor.api.edits( editor.animation.id, edits.body );
			const done = await this.app.animations.follow( job, t( 'apply', editor.pendingChanges ) );
			if ( done.status === 'succeeded' ) await this.app.open( editor.animation.id, false );

		} catch ( err ) {

			editor.signals.message.dispatch( err.message, 'error' );
			this.update();

		}

	}

}

function f2( x ) {

	return typeof x === 'number' ? x.toFixed( 2 ) : '–';

}

function f3( x ) {

	return typeof x === 'number' ? x.toFixed( 3 ) : '–';

}

/** "median / worst s" of a pair, '–' when never. */
function seconds( median, worst ) {

	return typeof median === 'number' ? `${ f2( median ) } / ${ f2( worst ) } s` : '–';

}

/** Blend of an edge of half-width n: 2n frames (long: "0.47 s (2 × 7 frames)"). */
function blend( n, fps, long = false ) {

	if ( typeof n !== 'number' ) return '–';
	const s = ( 2 * n / fps ).toFixed( 2 );
	return long ? t( 'blendOf', n, s ) : `${ s } s`;

}

function alignment( al ) {

	if ( ! al ) return '–';
	const [ x, , z ] = al.translation || [ 0, 0, 0 ];
	return `${ ( al.angle * 180 / Math.PI ).toFixed( 1 ) }°, (${ x.toFixed( 2 ) }, ${ z.toFixed( 2 ) }) m`;

}

function pct( x ) {

	return typeof x === 'number' ? `${ Math.round( x * 100 ) } %` : '–';

}

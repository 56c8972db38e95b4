// GraphView: the motion graph of the draft drawn with cytoscape (circle layout: every motion's
// transitions stay readable however many there are between two motions):
// motions as nodes, loops as self edges (skips, transitions within one motion, as self edges on the
// other side), transitions as edges, labelled with their DistMotion
// cost (metres summed over joints; "new" until the splices are recomputed). Bridges (transitions
// the builder synthesized, graph.json `synthesized: true`) are dashed, one colour for joins (they
// connect motions that could not reach one another) and one for shortcuts (they shorten switch
// waits); a legend under the graph says which is which.

import cytoscape from 'cytoscape';
import { t } from './i18n.js';

export function transitionKey( tr ) {

	return `${ tr.from }/${ tr.to }/${ tr.from_frame }/${ tr.to_frame }`;

}

/** Cost of a draft transition in the built graph, or null when it is new or moved. */
export function builtTransition( graph, tr ) {

	const k = transitionKey( tr );
	const i = graph.transitions.findIndex( ( g ) => transitionKey( g ) === k );
	return i >= 0 ? { index: i, edge: graph.transitions[ i ] } : null;

}

/** 'join' or 'shortcut' for a bridge (graph.json transition with `synthesized: true`), else null. */
export function bridgeKind( edge ) {

	if ( ! edge || ! edge.synthesized ) return null;
	return edge.bridge === 'shortcut' ? 'shortcut' : 'join';

}

// edge colours, shared by the cytoscape style and the legend
const COLOURS = { transition: '#6c7691', loop: '#7ddc8a', join: '#ff5fa2', shortcut: '#4fd1e8', pending: '#ff9f43', warn: '#ffd24a' };

function short( name ) {

	return name.length > 22 ? name.slice( 0, 21 ) + '…' : name;

}

export class GraphView {

	constructor( editor, container ) {

		this.editor = editor;
		this.container = container;
		this.cy = null;
		editor.signals.animationLoaded.add( () => this.rebuild( true ) );
		editor.signals.draftChanged.add( () => this.rebuild( false ) );
		editor.signals.selectionChanged.add( () => this.highlight() );

	}

	elements() {

		const { draft, graph } = this.editor;
		const health = graph.health || {};
		const bad = new Set( [ ...( health.dead_ends || [] ), ...( health.unreachable || [] ) ] );
		const els = [];
		for ( const m of graph.motions ) {

			const loop = draft.loops[ m.id ];
			els.push( { data: { id: m.id, label: `${ m.id } ${ short( draft.names[ m.id ] ) }\n${ t( 'loopLabel', loop ) }` }, classes: bad.has( m.id ) ? 'warn' : '' } );
			if ( loop ) {

				const same = m.loop && m.loop.start === loop.start && m.loop.end === loop.end;
				els.push( { data: { id: `loop:${ m.id }`, source: m.id, target: m.id, label: same ? m.loop.cost.toFixed( 2 ) : 'new' }, classes: 'loop' } );

			}

		}

		draft.transitions.forEach( ( tr, i ) => {

			const built = builtTransition( graph, tr );
			const kind = built ? bridgeKind( built.edge ) : null;
			const skip = tr.from === tr.to ? ' skip' : ''; // a jump within one motion (graph-json.md "Skips")
			els.push( { data: { id: `t${ i }`, index: i, source: tr.from, target: tr.to, label: built ? built.edge.cost.toFixed( 2 ) : 'new' }, classes: ( built ? ( kind ? `bridge ${ kind }` : '' ) : 'pending' ) + skip } );

		} );
		return els;

	}

	rebuild( layout ) {

		if ( ! this.editor.graph ) return;
		const positions = this.cy && ! layout ? Object.fromEntries( this.cy.nodes().map( ( n ) => [ n.id(), { ...n.position() } ] ) ) : null;
		if ( this.cy ) this.cy.destroy();
		this.cy = cytoscape( {
			container: this.container,
			elements: this.elements(),
			minZoom: 0.2,
			maxZoom: 1.6,
			style: [
				{ selector: 'node', style: { label: 'data(label)', 'text-wrap': 'wrap', 'text-max-width': 120, color: '#e8eaf0', 'font-size': 15, 'background-color': '#5b7bd6', 'text-valign': 'bottom', 'text-margin-y': 5, width: 30, height: 30 } },
				{ selector: 'node.warn', style: { 'background-color': COLOURS.warn } },
				{ selector: 'edge', style: { width: 1.2, 'curve-style': 'bezier', 'target-arrow-shape': 'triangle', 'arrow-scale': 0.7, 'line-color': COLOURS.transition, 'target-arrow-color': COLOURS.transition, label: 'data(label)', 'font-size': 10, color: '#9aa3b5', 'text-rotation': 'autorotate' } },
				{ selector: 'edge.loop', style: { 'line-color': COLOURS.loop, 'target-arrow-color': COLOURS.loop, 'loop-direction': '0deg', 'loop-sweep': '50deg' } },
				{ selector: 'edge.skip', style: { 'loop-direction': '180deg', 'loop-sweep': '40deg' } },
				{ selector: 'edge.bridge', style: { width: 2.2, 'line-style': 'dashed', 'line-dash-pattern': [ 7, 4 ], 'z-index': 5 } },
				{ selector: 'edge.join', style: { 'line-color': COLOURS.join, 'target-arrow-color': COLOURS.join, color: COLOURS.join } },
				{ selector: 'edge.shortcut', style: { 'line-color': COLOURS.shortcut, 'target-arrow-color': COLOURS.shortcut, color: COLOURS.shortcut } },
				{ selector: 'edge.pending', style: { 'line-style': 'dashed', 'line-dash-pattern': [ 3, 3 ], 'line-color': COLOURS.pending, 'target-arrow-color': COLOURS.pending } },
				{ selector: 'edge.selected', style: { width: 4, 'line-color': '#ffffff', 'target-arrow-color': '#ffffff', color: '#ffffff', 'font-size': 14, 'z-index': 10 } },
			],
			layout: positions ? { name: 'preset', positions: ( n ) => positions[ n.id() ] || { x: 0, y: 0 } } : { name: 'circle', padding: 40, avoidOverlap: true, spacingFactor: 1.2, sort: ( x, y ) => x.id().localeCompare( y.id(), 'en', { numeric: true } ) },
		} );
		this.cy.on( 'tap', 'edge', ( e ) => {

			const i = e.target.data( 'index' );
			if ( i !== undefined ) this.editor.select( i );
			else if ( e.target.hasClass( 'loop' ) ) this.editor.selectLoop( e.target.source().id() );

		} );
		this.highlight();
		this.container.dataset.edges = String( this.editor.draft.transitions.length );
		this.container.dataset.nodes = String( this.editor.graph.motions.length );
		this.container.dataset.bridges = String( this.cy.edges( '.bridge' ).length );
		this.legend();

	}

	// the legend under the graph: a line of each kind of edge (bridges only when there are some)
	legend() {

		let box = this.container.parentElement.querySelector( '.graph-legend' );
		if ( ! box ) {

			box = document.createElement( 'ul' );
			box.className = 'graph-legend';
			this.container.after( box );

		}

		const has = ( sel ) => this.cy.elements( sel ).length > 0;
		const rows = [
			[ 'transition', 'legendTransition', true ],
			[ 'loop', 'legendLoop', true ],
			[ 'join', 'legendJoin', has( 'edge.join' ) ],
			[ 'shortcut', 'legendShortcut', has( 'edge.shortcut' ) ],
			[ 'pending', 'legendPending', has( 'edge.pending' ) ],
			[ 'warn', 'legendWarn', has( 'node.warn' ) ],
		];
		box.textContent = '';
		for ( const [ kind, key, shown ] of rows ) {

			if ( ! shown ) continue;
			const li = document.createElement( 'li' );
			li.dataset.kind = kind;
			const mark = document.createElement( 'span' );
			mark.className = `mark ${ kind }`;
			mark.style.setProperty( '--colour', COLOURS[ kind ] );
			li.append( mark, t( key ) );
			box.append( li );

		}

	}

	highlight() {

		if ( ! this.cy ) return;
		this.cy.edges().removeClass( 'selected' );
		if ( this.editor.selected >= 0 ) this.cy.$id( `t${ this.editor.selected }` ).addClass( 'selected' );
		if ( this.editor.selectedLoop ) this.cy.$id( `loop:${ this.editor.selectedLoop }` ).addClass( 'selected' );

	}

}

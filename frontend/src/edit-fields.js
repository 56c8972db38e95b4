// EditFields: every correction of the graph without a pointer (issue 15, item 4): number fields for
// each motion's loop (start, end), a list to pick a transition and number fields for its frames,
// a form to add a transition (undo and redo have their keys in app.js: Ctrl+Z, Ctrl+Shift+Z / Ctrl+Y).
// The same commands as the canvases' drags and clicks, so history, preview and Apply are shared.

import { $, el } from './dom.js';
import { t } from './i18n.js';
import { AddTransitionCommand, MoveTransitionCommand, SetLoopCommand } from './commands.js';

const transitionText = ( tr ) => `${ tr.from } ${ tr.from_frame } → ${ tr.to } ${ tr.to_frame }`;

export class EditFields {

	constructor( editor ) {

		this.editor = editor;
		editor.signals.animationLoaded.add( () => this.loaded() );
		editor.signals.draftChanged.add( () => this.update() );
		editor.signals.selectionChanged.add( () => this.update() );
		$( 'transition-pick' ).addEventListener( 'change', ( e ) => editor.select( Number( e.target.value ) ) );
		for ( const key of [ 'from_frame', 'to_frame' ] ) {

			$( `sel-${ key }` ).addEventListener( 'change', ( e ) => this.run( () => new MoveTransitionCommand( editor, editor.selected, { [ key ]: e.target.valueAsNumber } ) ) );

		}

		$( 'add-transition-form' ).addEventListener( 'submit', ( e ) => {

			e.preventDefault();
			this.run( () => new AddTransitionCommand( editor, { from: $( 'add-from' ).value, to: $( 'add-to' ).value,
				from_frame: $( 'add-from-frame' ).valueAsNumber, to_frame: $( 'add-to-frame' ).valueAsNumber } ) );

		} );

	}

	/** Execute the command made by `make`; a refused value is said and the field shows the draft again. */
	run( make ) {

		try {

			this.editor.execute( make() );

		} catch ( err ) {

			this.editor.signals.message.dispatch( err.message, 'error' );
			this.update();

		}

	}

	loaded() {

		const { editor } = this;
		if ( ! editor.graph ) return;
		const loops = $( 'loop-fields' );
		loops.textContent = '';
		for ( const m of editor.graph.motions ) {

			const max = m.frames - 1;
			const start = el( 'input', { type: 'number', min: 0, max, step: 1, id: `loop-start-${ m.id }`, dataset: { motion: m.id, end: 'start' } } );
			const end = el( 'input', { type: 'number', min: 0, max, step: 1, id: `loop-end-${ m.id }`, dataset: { motion: m.id, end: 'end' } } );
			const set = () => {

				if ( Number.isNaN( start.valueAsNumber ) || Number.isNaN( end.valueAsNumber ) ) return; // both are needed for a loop
				this.run( () => new SetLoopCommand( editor, m.id, { start: start.valueAsNumber, end: end.valueAsNumber } ) );

			};
			start.addEventListener( 'change', set );
			end.addEventListener( 'change', set );
			loops.append( el( 'fieldset', { className: 'loop-fields' }, el( 'legend', {}, t( 'loopOf', m.id, editor.draft.names[ m.id ] || m.name || m.id ) ),
				el( 'label', { htmlFor: start.id }, t( 'loopStart' ) ), start, el( 'label', { htmlFor: end.id }, t( 'loopEnd' ) ), end ) );

		}

		for ( const id of [ 'add-from', 'add-to' ] ) {

			const s = $( id );
			s.textContent = '';
			for ( const m of editor.graph.motions ) s.append( el( 'option', { value: m.id }, `${ m.id } ${ editor.draft.names[ m.id ] || m.name || '' }` ) );

		}

		if ( editor.graph.motions.length > 1 ) $( 'add-to' ).value = editor.graph.motions[ 1 ].id;
		this.update();

	}

	update() {

		const { editor } = this;
		if ( ! editor.draft || ! editor.graph ) return;
		for ( const m of editor.graph.motions ) {

			const loop = editor.draft.loops[ m.id ];
			for ( const k of [ 'start', 'end' ] ) {

				const input = $( `loop-${ k }-${ m.id }` );
				if ( input && document.activeElement !== input ) input.value = loop ? String( loop[ k ] ) : '';

			}

		}

		const pick = $( 'transition-pick' );
		pick.textContent = '';
		pick.append( el( 'option', { value: '-1' }, t( 'noTransitionPicked' ) ) );
		editor.draft.transitions.forEach( ( tr, i ) => pick.append( el( 'option', { value: String( i ) }, transitionText( tr ) ) ) );
		pick.value = String( editor.selected );
		const sel = editor.selected >= 0 ? editor.draft.transitions[ editor.selected ] : null;
		for ( const key of [ 'from_frame', 'to_frame' ] ) {

			const input = $( `sel-${ key }` );
			input.disabled = ! sel;
			if ( sel ) {

				const id = key === 'from_frame' ? sel.from : sel.to;
				const m = editor.graph.motions.find( ( x ) => x.id === id );
				input.max = m ? String( m.frames - 1 ) : '';
				if ( document.activeElement !== input ) input.value = String( sel[ key ] );

			} else {

				input.value = '';

			}

		}

	}

}

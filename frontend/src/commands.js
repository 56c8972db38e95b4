// Edit commands of the editor: each changes `editor.draft` in `execute()` and restores it in
// `undo()`, then dispatches `editor.signals.draftChanged`. Drags and typing merge through
// `update(cmd)` (see History). Commands check their input and throw an Error saying what is
// wrong before anything changes.

const MAX_NAME = 200; // the server's limit on motion names, characters

function changed( editor, cmd ) {

	editor.signals.draftChanged.dispatch( cmd );

}

function checkLoop( draft, id, loop ) {

	if ( ! ( id in draft.frames ) ) throw new Error( `no motion ${ id } in this graph` );
	if ( loop === null ) return null;
	const F = draft.frames[ id ];
	const { start, end } = loop;
	if ( ! Number.isInteger( start ) || ! Number.isInteger( end ) || ! ( 1 <= start && start < end && end < F ) ) {

		throw new Error( `loop of ${ id }: need 1 <= start < end <= ${ F - 1 }, got start=${ start }, end=${ end }` );

	}

	return { start, end };

}

/** Set (or with null remove) the loop of one motion: {start, end}, graph.json semantics. */
export class SetLoopCommand {

	constructor( editor, motionId, loop ) {

		this.editor = editor;
		this.name = 'loop';
		this.target = `loop:${ motionId }`;
		this.updatable = true;
		this.motionId = motionId;
		this.newLoop = checkLoop( editor.draft, motionId, loop );
		const old = editor.draft.loops[ motionId ];
		this.oldLoop = old ? { ...old } : null;

	}

	execute() {

		this.editor.draft.loops[ this.motionId ] = this.newLoop && { ...this.newLoop };
		changed( this.editor, this );

	}

	undo() {

		this.editor.draft.loops[ this.motionId ] = this.oldLoop && { ...this.oldLoop };
		changed( this.editor, this );

	}

	update( cmd ) {

		this.newLoop = cmd.newLoop;
		this.execute();

	}

}

function checkTransition( draft, t ) {

	for ( const k of [ 'from', 'to', 'from_frame', 'to_frame' ] ) {

		if ( t[ k ] === undefined ) throw new Error( `a transition needs "${ k }"` );

	}

	// within one motion a transition is a skip (graph-json.md "Skips"): it must jump, or it is the next frame
	if ( t.from === t.to && t.to_frame === t.from_frame + 1 ) throw new Error( `a transition within ${ t.from } from frame ${ t.from_frame } to the next frame plays anyway; a skip must jump` );
	draft.checkFrame( t.from, t.from_frame, 'transition source' );
	draft.checkFrame( t.to, t.to_frame, 'transition target' );
	return { from: t.from, to: t.to, from_frame: t.from_frame, to_frame: t.to_frame };

}

/** Add a transition (after `from_frame` of `from` the player shows `to_frame` of `to`). */
export class AddTransitionCommand {

	constructor( editor, transition ) {

		this.editor = editor;
		this.name = 'add transition';
		this.transition = checkTransition( editor.draft, transition );
		this.index = - 1;

	}

	execute() {

		const list = this.editor.draft.transitions;
		this.index = list.length;
		list.push( { ...this.transition } );
		this.editor.selected = this.index;
		changed( this.editor, this );

	}

	undo() {

		this.editor.draft.transitions.splice( this.index, 1 );
		if ( this.editor.selected === this.index ) this.editor.selected = - 1;
		changed( this.editor, this );

	}

}

/** Move the ends of transition `index`: any of from_frame, to_frame (and from, to). */
export class MoveTransitionCommand {

	constructor( editor, index, changes ) {

		const list = editor.draft.transitions;
		if ( ! ( index >= 0 && index < list.length ) ) throw new Error( `no transition ${ index } (the graph has ${ list.length })` );
		this.editor = editor;
		this.name = 'move transition';
		this.target = `transition:${ index }`;
		this.updatable = true;
		this.index = index;
		this.oldTransition = { ...list[ index ] };
		this.newTransition = checkTransition( editor.draft, { ...list[ index ], ...changes } );

	}

	execute() {

		this.editor.draft.transitions[ this.index ] = { ...this.newTransition };
		changed( this.editor, this );

	}

	undo() {

		this.editor.draft.transitions[ this.index ] = { ...this.oldTransition };
		changed( this.editor, this );

	}

	update( cmd ) {

		this.newTransition = cmd.newTransition;
		this.execute();

	}

}

/** Remove transition `index`. */
export class RemoveTransitionCommand {

	constructor( editor, index ) {

		const list = editor.draft.transitions;
		if ( ! ( index >= 0 && index < list.length ) ) throw new Error( `no transition ${ index } (the graph has ${ list.length })` );
		this.editor = editor;
		this.name = 'remove transition';
		this.index = index;
		this.removed = { ...list[ index ] };

	}

	execute() {

		this.editor.draft.transitions.splice( this.index, 1 );
		if ( this.editor.selected === this.index ) this.editor.selected = - 1;
		else if ( this.editor.selected > this.index ) this.editor.selected --;
		changed( this.editor, this );

	}

	undo() {

		this.editor.draft.transitions.splice( this.index, 0, { ...this.removed } );
		this.editor.selected = this.index;
		changed( this.editor, this );

	}

}

/** Rename a motion (the name on its button in the viewer). */
export class RenameMotionCommand {

	constructor( editor, motionId, name ) {

		if ( ! ( motionId in editor.draft.names ) ) throw new Error( `no motion ${ motionId } in this graph` );
		const n = String( name ).trim();
		if ( ! n || n.length > MAX_NAME ) throw new Error( `a motion name needs 1 to ${ MAX_NAME } characters` );
		this.editor = editor;
		this.name = 'rename';
		this.target = `name:${ motionId }`;
		this.updatable = true;
		this.motionId = motionId;
		this.oldName = editor.draft.names[ motionId ];
		this.newName = n;

	}

	execute() {

		this.editor.draft.names[ this.motionId ] = this.newName;
		changed( this.editor, this );

	}

	undo() {

		this.editor.draft.names[ this.motionId ] = this.oldName;
		changed( this.editor, this );

	}

	update( cmd ) {

		this.newName = cmd.newName;
		this.execute();

	}

}

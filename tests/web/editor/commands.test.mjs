// Editor commands without a browser: execute, undo, redo and compare the draft; merging of drags;
// refusals that change nothing; the edits sent to the server.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Editor } from '../../../frontend/src/editor.js';
import { Draft } from '../../../frontend/src/draft.js';
import { History } from '../../../frontend/src/history.js';
import {
	AddTransitionCommand, MoveTransitionCommand, RemoveTransitionCommand, RenameMotionCommand, SetLoopCommand,
} from '../../../frontend/src/commands.js';

// a small graph.json (DESIGN.md section 3): three motions, two transitions
function graph() {

	return {
		format: 'kinegraph.graph/1', fps: 30,
		motions: [
			{ id: 'm1', name: 'arm raise', frames: 200, loop: { start: 40, end: 130, cost: 0.3 } },
			{ id: 'm2', name: 'lunge', frames: 150, loop: null },
			{ id: 'm3', name: 'twist', frames: 300, loop: { start: 100, end: 180, cost: 0.5 } },
		],
		transitions: [
			{ from: 'm1', to: 'm3', from_frame: 100, to_frame: 120, cost: 1.2 },
			{ from: 'm3', to: 'm1', from_frame: 170, to_frame: 50, cost: 1.4 },
		],
	};

}

function editor( now = () => 0 ) {

	const e = new Editor( null, { now } );
	e.setGraph( { id: 'a1', name: 'demo', motion_ids: [ 'x', 'y', 'z' ] }, graph() );
	return e;

}

const snapshot = ( e ) => JSON.parse( JSON.stringify( { loops: e.draft.loops, transitions: e.draft.transitions, names: e.draft.names } ) );

// every command kind: execute changes the draft as asked, undo restores it exactly, redo repeats it
const CASES = [
	[ 'move a loop end', ( e ) => new SetLoopCommand( e, 'm1', { start: 45, end: 128 } ), ( s ) => assert.deepEqual( s.loops.m1, { start: 45, end: 128 } ) ],
	[ 'remove a loop', ( e ) => new SetLoopCommand( e, 'm3', null ), ( s ) => assert.equal( s.loops.m3, null ) ],
	[ 'add a loop', ( e ) => new SetLoopCommand( e, 'm2', { start: 20, end: 90 } ), ( s ) => assert.deepEqual( s.loops.m2, { start: 20, end: 90 } ) ],
	[ 'add a transition', ( e ) => new AddTransitionCommand( e, { from: 'm2', to: 'm1', from_frame: 60, to_frame: 70 } ),
		( s ) => assert.deepEqual( s.transitions[ 2 ], { from: 'm2', to: 'm1', from_frame: 60, to_frame: 70 } ) ],
	[ 'add a skip within a motion', ( e ) => new AddTransitionCommand( e, { from: 'm1', to: 'm1', from_frame: 60, to_frame: 120 } ),
		( s ) => assert.deepEqual( s.transitions[ 2 ], { from: 'm1', to: 'm1', from_frame: 60, to_frame: 120 } ) ],
	[ 'move a transition', ( e ) => new MoveTransitionCommand( e, 0, { from_frame: 110, to_frame: 125 } ),
		( s ) => assert.deepEqual( s.transitions[ 0 ], { from: 'm1', to: 'm3', from_frame: 110, to_frame: 125 } ) ],
	[ 'remove a transition', ( e ) => new RemoveTransitionCommand( e, 0 ),
		( s ) => assert.deepEqual( s.transitions, [ { from: 'm3', to: 'm1', from_frame: 170, to_frame: 50 } ] ) ],
	[ 'rename a motion', ( e ) => new RenameMotionCommand( e, 'm2', '  forward lunge ' ), ( s ) => assert.equal( s.names.m2, 'forward lunge' ) ],
];

for ( const [ name, make, check ] of CASES ) {

	test( `${ name }: execute, undo, redo`, () => {

		const e = editor();
		const before = snapshot( e );
		let dispatched = 0;
		e.signals.draftChanged.add( () => dispatched ++ );
		e.execute( make( e ) );
		const after = snapshot( e );
		check( after );
		assert.notDeepEqual( after, before );
		assert.ok( dispatched > 0, 'panels are told the draft changed' );
		assert.equal( e.pendingChanges, 1 );
		e.undo();
		assert.deepEqual( snapshot( e ), before );
		assert.equal( e.pendingChanges, 0 );
		assert.ok( ! e.history.canUndo && e.history.canRedo );
		e.redo();
		assert.deepEqual( snapshot( e ), after );

	} );

}

test( 'a sequence of edits undoes back to the built graph in reverse order', () => {

	const e = editor();
	const states = [ snapshot( e ) ];
	e.execute( new MoveTransitionCommand( e, 1, { to_frame: 60 } ) );
	states.push( snapshot( e ) );
	e.execute( new RemoveTransitionCommand( e, 0 ) );
	states.push( snapshot( e ) );
	e.execute( new AddTransitionCommand( e, { from: 'm1', to: 'm2', from_frame: 90, to_frame: 30 } ) );
	states.push( snapshot( e ) );
	e.execute( new SetLoopCommand( e, 'm1', { start: 41, end: 131 } ) );
	states.push( snapshot( e ) );
	for ( let k = states.length - 2; k >= 0; k -- ) {

		e.undo();
		assert.deepEqual( snapshot( e ), states[ k ] );

	}

	assert.equal( e.undo(), null, 'nothing left to undo' );
	for ( let k = 1; k < states.length; k ++ ) {

		e.redo();
		assert.deepEqual( snapshot( e ), states[ k ] );

	}

} );

test( 'a new edit after an undo drops the redo stack', () => {

	const e = editor();
	e.execute( new RenameMotionCommand( e, 'm1', 'a' ) );
	e.undo();
	e.execute( new RenameMotionCommand( e, 'm3', 'b' ) );
	assert.equal( e.history.canRedo, false );
	assert.equal( e.redo(), null );
	assert.equal( e.draft.names.m1, 'arm raise' );

} );

test( 'a drag of one transition end merges into one undo step; a pause or another target does not', () => {

	let clock = 0;
	const e = editor( () => clock );
	for ( const f of [ 101, 102, 103, 104 ] ) {

		e.execute( new MoveTransitionCommand( e, 0, { from_frame: f } ) );
		clock += 50;

	}

	assert.equal( e.history.undos.length, 1 );
	assert.equal( e.draft.transitions[ 0 ].from_frame, 104 );
	e.undo();
	assert.equal( e.draft.transitions[ 0 ].from_frame, 100, 'one undo restores the frame before the drag' );
	e.redo();
	assert.equal( e.draft.transitions[ 0 ].from_frame, 104 );
	clock += 5000;
	e.execute( new MoveTransitionCommand( e, 0, { from_frame: 105 } ) );
	e.execute( new MoveTransitionCommand( e, 1, { from_frame: 171 } ) );
	assert.equal( e.history.undos.length, 3 );

} );

test( 'the steps of one drag merge however slowly they come; the next drag is its own step', () => {

	let clock = 0;
	const e = editor( () => clock );
	const drag = ( ends ) => ends.forEach( ( end, k ) => {

		e.execute( new SetLoopCommand( e, 'm1', { start: 40, end } ), { merge: k > 0 } );
		clock += 2000;

	} );
	drag( [ 129, 127, 125 ] );
	drag( [ 124, 120 ] );
	assert.equal( e.history.undos.length, 2 );
	e.undo();
	assert.deepEqual( e.draft.loops.m1, { start: 40, end: 125 } );
	e.undo();
	assert.deepEqual( e.draft.loops.m1, { start: 40, end: 130 } );

} );

test( 'typing a name merges; undo gives back the old name', () => {

	let clock = 0;
	const e = editor( () => clock );
	for ( const n of [ 'A', 'Ar', 'Arm' ] ) {

		e.execute( new RenameMotionCommand( e, 'm1', n ) );
		clock += 100;

	}

	assert.equal( e.history.undos.length, 1 );
	e.undo();
	assert.equal( e.draft.names.m1, 'arm raise' );

} );

test( 'bad edits are refused with a reason and change nothing', () => {

	const e = editor();
	const before = snapshot( e );
	const bad = [
		[ () => new SetLoopCommand( e, 'm1', { start: 130, end: 40 } ), /start < end/ ],
		[ () => new SetLoopCommand( e, 'm1', { start: 0, end: 40 } ), /1 <= start/ ],
		[ () => new SetLoopCommand( e, 'm1', { start: 10, end: 200 } ), /<= 199/ ],
		[ () => new SetLoopCommand( e, 'm9', { start: 10, end: 20 } ), /no motion m9/ ],
		[ () => new AddTransitionCommand( e, { from: 'm1', to: 'm1', from_frame: 1, to_frame: 2 } ), /next frame plays anyway; a skip must jump/ ],
		[ () => new AddTransitionCommand( e, { from: 'm1', to: 'm2', from_frame: 1, to_frame: 150 } ), /outside m2 \(0\.\.149\)/ ],
		[ () => new AddTransitionCommand( e, { from: 'm1', to: 'm2', from_frame: 1 } ), /to_frame/ ],
		[ () => new MoveTransitionCommand( e, 5, { from_frame: 1 } ), /no transition 5/ ],
		[ () => new MoveTransitionCommand( e, 0, { from_frame: - 1 } ), /outside m1/ ],
		[ () => new RemoveTransitionCommand( e, 2 ), /no transition 2/ ],
		[ () => new RenameMotionCommand( e, 'm1', '   ' ), /1 to 200 characters/ ],
	];
	for ( const [ make, why ] of bad ) assert.throws( make, why );
	assert.deepEqual( snapshot( e ), before );
	assert.equal( e.history.canUndo, false );

} );

test( 'removing a transition keeps the selection on the same transition; undo selects it again', () => {

	const e = editor();
	e.select( 1 );
	e.execute( new RemoveTransitionCommand( e, 0 ) );
	assert.equal( e.selected, 0 );
	assert.deepEqual( e.draft.transitions[ e.selected ], { from: 'm3', to: 'm1', from_frame: 170, to_frame: 50 } );
	e.undo();
	assert.equal( e.selected, 0 );
	e.execute( new RemoveTransitionCommand( e, 0 ) );
	assert.equal( e.selected, - 1, 'the removed transition is no longer selected' );

} );

test( 'edits sent to the server: changed loops only, the full transition list when it changed', () => {

	const e = editor();
	assert.equal( e.draft.editsFor( e.base ), null );
	e.execute( new SetLoopCommand( e, 'm3', { start: 101, end: 181 } ) );
	assert.deepEqual( e.draft.editsFor( e.base ), { body: { loops: { m3: { start: 101, end: 181 } } }, renamed: [] } );
	e.execute( new MoveTransitionCommand( e, 0, { to_frame: 121 } ) );
	const { body } = e.draft.editsFor( e.base );
	assert.deepEqual( body.transitions, [
		{ from: 'm1', to: 'm3', from_frame: 100, to_frame: 121 },
		{ from: 'm3', to: 'm1', from_frame: 170, to_frame: 50 },
	] );
	e.undo();
	e.undo();
	e.execute( new RenameMotionCommand( e, 'm2', 'lunge!' ) );
	// a rename alone still makes a new version (the package holds the buttons' names)
	assert.deepEqual( e.draft.editsFor( e.base ), { body: { transitions: e.base.transitions }, renamed: [ 'm2' ] } );

} );

test( 'the draft is a copy: editing never changes the graph.json it came from', () => {

	const g = graph();
	const frozen = JSON.stringify( g );
	const e = new Editor( null );
	e.setGraph( { id: 'a', motion_ids: [] }, g );
	e.execute( new MoveTransitionCommand( e, 0, { from_frame: 111 } ) );
	e.execute( new SetLoopCommand( e, 'm1', null ) );
	e.execute( new RenameMotionCommand( e, 'm1', 'x' ) );
	assert.equal( JSON.stringify( g ), frozen );
	assert.equal( e.base.transitions[ 0 ].from_frame, 100 );
	const d = new Draft( g );
	const c = d.clone();
	c.loops.m1.start = 1;
	assert.equal( d.loops.m1.start, 40 );

} );

test( 'a moved transition counts as one change', () => {

	const e = editor();
	e.execute( new MoveTransitionCommand( e, 0, { from_frame: 101 } ) );
	e.execute( new MoveTransitionCommand( e, 1, { from_frame: 171 } ) );
	assert.equal( e.pendingChanges, 2 );
	e.execute( new AddTransitionCommand( e, { from: 'm2', to: 'm3', from_frame: 10, to_frame: 110 } ) );
	assert.equal( e.pendingChanges, 3 );

} );

test( 'History without an editor: stacks and the changed signal', () => {

	const h = new History();
	const log = [];
	const cmd = { execute: () => log.push( 'x' ), undo: () => log.push( 'u' ) };
	let signals = 0;
	h.changed.add( () => signals ++ );
	h.execute( cmd );
	h.undo();
	h.redo();
	assert.deepEqual( log, [ 'x', 'u', 'x' ] );
	assert.equal( signals, 3 );
	h.clear();
	assert.ok( ! h.canUndo && ! h.canRedo );

} );

// The JavaScript playback model and player (viewer/src/playback-model.js, graph-player.js) against the Python reference
// (backend/kinegraph/motion/graph/playback.py) on the golden cases tests/golden/playback_cases.json
// (real builds and a hand-made graph; made by tests/golden/make_playback_cases.py). Waits are
// whole numbers of steps and compared exactly; world matrices to 1e-9.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { REPO } from './fixture.mjs';
import { FORMAT, GraphPlayer, ViewerPackage, modelFromManifest } from '../../../viewer/src/player.js';
import { requestWaits } from './playback-helpers.mjs';

const GOLDEN = JSON.parse( readFileSync( join( REPO, 'tests', 'golden', 'playback_cases.json' ), 'utf8' ) );
const inf = ( v ) => ( v === null ? Infinity : v ); // the JSON's null is "never"

/** A package with the golden graph's manifest and no blocks (playback needs no frames). */
function packageOf( graph ) {

	return new ViewerPackage( { format: FORMAT, joint_names: [], quantisation: { position_bits: 8 }, blocks: [], splices: [], ...graph } );

}

/** The Python answer shape of a JS plan. */
function planOf( p ) {

	return p === null ? null : { transition: p.transition, wait: p.wait, frame_wait: p.frameWait, first_wait: p.firstWait, route: p.route };

}

/** The Python answer shape of GraphPlayer.request's result. */
function answerOf( r ) {

	if ( ! r.ok ) return null;
	return { transition: r.transition, wait: r.waitFrames, frame_wait: r.frameWaitFrames, first_wait: r.firstFrames, route: r.transitions };

}

test( 'the golden file holds the real builds and the hand-made graph', () => {

	const names = GOLDEN.cases.map( ( c ) => c.name );
	assert.deepEqual( names, [ 'hand-made', 'kindergator-p577', 'kindergator-p565' ] );
	for ( const c of GOLDEN.cases ) assert.ok( c.plans.length > 300 && c.scripts.length >= 5 && c.tap_waits.length > 0, c.name );

} );

for ( const c of GOLDEN.cases ) {

	const ids = c.graph.motions.map( ( m ) => m.id );
	const M = ids.length;

	test( `${ c.name }: ranges, tap moments, G and reach equal the reference`, () => {

		const md = modelFromManifest( c.graph ); // also checks the stored ranges
		assert.deepEqual( Array.from( md.lo ), c.lo );
		assert.deepEqual( Array.from( md.hi ), c.hi );
		for ( let a = 0; a < M; a ++ ) assert.deepEqual( md.taps( a ), c.taps[ ids[ a ] ], `taps of ${ ids[ a ] }` );
		for ( let b = 0; b < M; b ++ ) assert.deepEqual( Array.from( md.stepsToReach[ b ] ), c.steps_to_reach[ ids[ b ] ].map( inf ), `G of ${ ids[ b ] }` );
		assert.deepEqual( md.reach(), c.reach );

	} );

	test( `${ c.name }: plans from every sampled moment to every motion equal the reference`, () => {

		const md = modelFromManifest( c.graph );
		let found = 0;
		for ( const q of c.plans ) {

			const got = planOf( md.plan( ids.indexOf( q.to ), ids.indexOf( q.from ), q.frame, q.r ) );
			const want = q.plan === null ? null : { ...q.plan, wait: inf( q.plan.wait ), frame_wait: inf( q.plan.frame_wait ), first_wait: inf( q.plan.first_wait ) };
			assert.deepEqual( got, want, `${ q.from }@${ q.frame }+${ q.r } -> ${ q.to }` );
			if ( want !== null ) found ++;

		}

		assert.ok( found > c.plans.length / 3, `${ found } of ${ c.plans.length } plans exist` );
		if ( c.name === 'hand-made' ) assert.ok( found < c.plans.length, 'the dead end reaches nothing' );

	} );

	test( `${ c.name }: requestWaits at every tap moment equals the reference's tap waits`, () => {

		const pkg = packageOf( c.graph );
		const md = modelFromManifest( c.graph );
		for ( const w of c.tap_waits ) {

			assert.deepEqual( requestWaits( pkg, w.from, w.to ), w.wait.map( inf ), `${ w.from } -> ${ w.to } (to the loop)` );
			assert.deepEqual( requestWaits( pkg, w.from, w.to, { frame: true } ), w.frame_wait.map( inf ), `${ w.from } -> ${ w.to } (to the first frame)` );
			assert.deepEqual( Array.from( md.tapWaits( ids.indexOf( w.from ), ids.indexOf( w.to ) ).first ), w.first );

		}

	} );

	test( `${ c.name }: canReach of a player standing at a sampled moment agrees with the plans`, () => {

		const player = new GraphPlayer( packageOf( c.graph ) );
		let checked = 0;
		for ( const q of c.plans ) {

			if ( q.r !== 0 || q.from === q.to ) continue;
			player.reset( q.from, q.frame );
			assert.equal( player.canReach( q.to ), q.plan !== null, `${ q.from }@${ q.frame } -> ${ q.to }` );
			checked ++;

		}

		assert.ok( checked > 100 );

	} );

	for ( const s of c.scripts ) {

		test( `${ c.name }: script "${ s.name }" shows the reference's frames, answers, events and world`, () => {

			const unavailable = new Set( s.unavailable || [] );
			const events = [];
			const player = new GraphPlayer( packageOf( c.graph ), {
				isAvailable: unavailable.size ? ( u ) => ! unavailable.has( u ) : null,
				onEvent: ( e ) => {

					if ( e.type === 'arrive' ) events.push( [ 'arrive', ids[ e.motion ], e.frameCount ] );

				},
			} );
			if ( s.reset ) player.reset( s.reset.motion, s.reset.frame );
			const asks = new Map();
			for ( const q of s.requests ) asks.set( q.step, [ ...( asks.get( q.step ) || [] ), q.motion ] );
			const answers = [];
			const shown = new Int32Array( 4 * s.steps );
			for ( let k = 0; k <= s.steps; k ++ ) {

				for ( const b of asks.get( k ) || [] ) answers.push( answerOf( player.request( b ) ) );
				if ( k === s.steps ) break;
				player.step();
				shown.set( [ player.motion, player.frame, player.edge, player.spliceFrame ], 4 * k );

			}

			for ( let k = 0; k < s.steps; k ++ ) {

				const got = Array.from( shown.subarray( 4 * k, 4 * k + 4 ) );
				const want = s.shown.slice( 4 * k, 4 * k + 4 );
				if ( got.some( ( v, i ) => v !== want[ i ] ) ) assert.fail( `step ${ k + 1 }: shown (motion, frame, edge, k) ${ got }, the reference ${ want }` );

			}

			assert.deepEqual( answers, s.answers );
			assert.deepEqual( events, s.events );
			for ( let r = 0; r < 4; r ++ ) for ( let col = 0; col < 4; col ++ ) {

				assert.ok( Math.abs( player.world[ col * 4 + r ] - s.world[ r ][ col ] ) < 1e-9, `world[${ r }][${ col }] ${ player.world[ col * 4 + r ] } vs ${ s.world[ r ][ col ] }` );

			}

		} );

	}

}

test( 'the hand-made case exercises every rule', () => {

	const c = GOLDEN.cases.find( ( x ) => x.name === 'hand-made' );
	const md = modelFromManifest( c.graph );
	const T = md.transitionCount;
	const seen = new Set();
	for ( const s of c.scripts ) {

		for ( let k = 4; k < s.shown.length; k += 4 ) {

			const [ pm, pf, pe, pk ] = s.shown.slice( k - 4, k );
			const [ m, f, e, kk ] = s.shown.slice( k, k + 4 );
			if ( e >= 0 && kk === 0 ) seen.add( md.edgeHalfWidth[ e ] === 0 ? 'n = 0 transition' : 'transition' );
			if ( e < - 1 && kk === 0 && md.edgeHalfWidth[ T + ( - e - 2 ) ] === 0 ) seen.add( 'n = 0 loop' );
			if ( e === - 1 && pe === - 1 && pm === m && f !== pf + 1 ) seen.add( m === pm && md.hasLoop[ m ] ? 'cut to the loop start' : 'cut to lo' );
			// standing just before the loop's entry and playing on past it (rule 2's exception)
			const L = md.loopEdge( m );
			if ( L >= 0 && e === - 1 && pe === - 1 && pm === m && pf + 1 === md.edgeEntry[ L ] && f === pf + 1 ) seen.add( 'past the loop' );
			if ( e >= 0 && kk === 0 ) { // a transition's first frame

				const b = md.edgeTarget[ e ];
				if ( md.hasLoop[ b ] && md.edgeTo[ e ] > md.edgeFrom[ T + b ] ) seen.add( 'landed after a loop' );
				if ( md.hasLoop[ b ] && md.edgeTo[ e ] < md.edgeTo[ T + b ] ) seen.add( 'landed before a loop' );
				if ( md.hasLoop[ pm ] && md.edgeEntry[ e ] > md.edgeFrom[ T + pm ] ) seen.add( 'exit after the loop end' );
				if ( s.requests.length === 0 && ! md.hasLoop[ pm ] && md.hasLoop[ b ] ) seen.add( 'home' ); // nobody asked

			}

		}

		if ( s.world.some( ( row, r ) => row.some( ( v, col ) => Math.abs( v - ( r === col ? 1 : 0 ) ) > 1e-6 ) ) ) seen.add( 'world moved' );
		if ( s.answers.some( ( a ) => a === null ) ) seen.add( 'unreachable request' );

	}

	const dead = md.reach().findIndex( ( row, a ) => row.every( ( v, b ) => v === ( a === b ) ) );
	assert.ok( dead >= 0 && ! md.hasLoop[ dead ], 'a loopless dead end' );
	assert.ok( ! md.hasLoop[ md.startMotion ], 'a loopless start motion' );
	for ( const rule of [ 'transition', 'n = 0 transition', 'n = 0 loop', 'cut to lo', 'cut to the loop start', 'past the loop', 'landed after a loop',
		'landed before a loop', 'home', 'exit after the loop end', 'world moved', 'unreachable request' ] ) assert.ok( seen.has( rule ), `no script shows: ${ rule } (${ [ ...seen ] })` );

} );

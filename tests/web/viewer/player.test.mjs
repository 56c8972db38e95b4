// Node unit tests of the viewer's player modules (viewer/src/player.js and what it re-exports) on
// a package made by the Python encoder (decoding, the /2 playback rules on its graph, drawing
// references), and of the manifest formats it reads.
// The rules themselves are checked against the Python reference in golden.test.mjs.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { makeFixture, folderFetch } from './fixture.mjs';
import { loadPackage, GraphPlayer, ViewerPackage, FORMAT, blockViews, decodeFrame, modelFromManifest } from '../../../viewer/src/player.js';
import { requestWaits, median, readPoint } from './playback-helpers.mjs';

let fx;
let pkg;

before( async () => {

	fx = makeFixture( 2000 );
	const arrived = [];
	pkg = await loadPackage( 'pkg/', { fetch: folderFetch( fx.dir ), onBlock: ( i ) => arrived.push( i ) } );
	assert.equal( arrived.length, pkg.manifest.blocks.length );

} );

after( () => fx && fx.cleanup() );

const T = ( i ) => pkg.manifest.transitions[ i ];
const S = ( i ) => pkg.manifest.splices[ i ];

/** The frame of the player's motion that the shown frame stands for (-1: a spliced frame of the source). */
function standsFor( player ) {

	if ( player.frame >= 0 ) return player.frame;
	const md = player.model;
	const e = player.currentEdge;
	const k = player.spliceFrame;
	return k >= md.edgeHalfWidth[ e ] ? md.edgeTo[ e ] + k - md.edgeHalfWidth[ e ] : - 1;

}

/** Whether the shown frame is one of motion b's loop (its first frame without a loop): "reaching" b. */
function inLoopOf( player, b ) {

	const md = player.model;
	const f = standsFor( player );
	if ( player.motion !== b || f < 0 ) return false;
	const L = md.loopEdge( b );
	return L < 0 || ( f >= md.edgeTo[ L ] && f <= md.edgeFrom[ L ] );

}

/** Step until the player has arrived in `target` and shows its captured frames; returns the shown sequence. */
function run( player, target, limit = 1000 ) {

	const seq = [];
	for ( let k = 0; k < limit; k ++ ) {

		player.step();
		seq.push( { motion: player.motion, frame: player.frame, splice: player.splice, k: player.spliceFrame, edge: player.edge, cloud: { ...player.cloudRef }, joint: { ...player.jointRef } } );
		if ( player.frame >= 0 && player.motion === target && ! player.pending ) return seq;

	}

	throw new Error( `did not arrive at ${ target }` );

}

test( 'decoder reads what the Python encoder wrote (positions within float32, joints exact)', () => {

	const out = new Float32Array( 3 );
	assert.ok( fx.truth.samples.length > 20 );
	for ( const s of fx.truth.samples ) {

		readPoint( pkg, s.block, s.local, s.i, out );
		for ( let k = 0; k < 3; k ++ ) assert.ok( Math.abs( out[ k ] - s.xyz[ k ] ) < 1e-5, `block ${ s.block } frame ${ s.local } point ${ s.i }: ${ out } vs ${ s.xyz }` );
		const j = pkg.blocks[ s.block ].joints;
		const o = s.local * pkg.jointCount * 3;
		assert.deepEqual( [ j[ o ], j[ o + 1 ], j[ o + 2 ] ], s.joint0.map( Math.fround ) );

	}

	// every frame of the motions' loops is there, and colours only where captured
	for ( const [ mi, mo ] of pkg.manifest.motions.entries() ) {

		for ( let f = mo.loop.start; f <= mo.loop.end; f ++ ) assert.ok( pkg.frameBlock[ mi ][ f ] >= 0 );
		const b = pkg.blocks[ pkg.frameBlock[ mi ][ mo.loop.start ] ];
		assert.equal( b.hasColors, mo.has_colors );

	}

} );

test( 'a damaged block is refused with a message', () => {

	const p = new ViewerPackage( pkg.manifest );
	assert.throws( () => p.setBlock( 0, new Uint8Array( 10 ) ), /download it again/ );

} );

test( 'blocks stay as downloaded: the package holds their bytes, a frame decodes into given arrays and leaves the bytes as they were', () => {

	let bytes = 0;
	for ( const b of pkg.blocks ) bytes += b.bytes.byteLength + ( b.runStart ? 8 * ( b.frames + 1 ) : 0 );
	assert.equal( pkg.residentBytes, bytes );
	assert.equal( bytes, pkg.manifest.blocks.reduce( ( s, b, i ) => s + pkg.memoryOf( i ), 0 ) );
	const positions = new Uint8Array( 3 * pkg.maxPointsPerFrame );
	const colors = new Uint8Array( 3 * pkg.maxPointsPerFrame );
	let decoded = 0;
	for ( const b of pkg.blocks ) {

		if ( ! b.points ) continue;
		const before = b.bytes.slice();
		// decoding the same frame twice, or after another one, gives the same points
		const f = b.frames - 1;
		const n = decodeFrame( b, f, positions, b.hasColors ? colors : null );
		assert.equal( n, b.offsets[ f + 1 ] - b.offsets[ f ] );
		const first = positions.slice( 0, 3 * n );
		const firstColors = colors.slice( 0, 3 * n );
		decodeFrame( b, 0, positions, b.hasColors ? colors : null );
		decodeFrame( b, f, positions, b.hasColors ? colors : null );
		assert.deepEqual( positions.slice( 0, 3 * n ), first );
		if ( b.hasColors ) assert.deepEqual( colors.slice( 0, 3 * n ), firstColors );
		assert.deepEqual( b.bytes, before );
		decoded ++;

	}

	assert.ok( decoded > 2 );
	assert.throws( () => blockViews( pkg.manifest, 0, new Uint8Array( 10 ) ), /download it again/ );

} );

test( 'idle, a motion loops: its frames up to the loop edge, the edge, then on from where it lands', () => {

	const player = new GraphPlayer( pkg );
	for ( const mi of [ 0, 1, 2 ] ) {

		player.reset( mi );
		const md = player.model;
		const L = md.loopEdge( mi );
		const { start, end } = pkg.manifest.motions[ mi ].loop;
		assert.equal( player.frame, start );
		const pass = end - start + 1;
		const seen = [];
		for ( let k = 0; k < 3 * pass; k ++ ) {

			player.step();
			seen.push( player.frame >= 0 ? player.frame : `k${ player.spliceFrame }` );
			assert.equal( player.motion, mi );
			assert.ok( player.edge === - 1 || player.edge === - ( mi + 2 ) );

		}

		// one pass: land + 1 .. entry - 1 captured, then the loop edge (2n spliced frames, or start when n = 0)
		const n = md.edgeHalfWidth[ L ];
		const at = seen.indexOf( md.edgeEntry[ L ] - 1, pass ); // in the second pass
		const edge = n === 0 ? [ start ] : Array.from( { length: 2 * n }, ( _, k ) => `k${ k }` );
		assert.deepEqual( seen.slice( at + 1, at + 1 + edge.length ), edge );
		assert.equal( seen[ at + 1 + edge.length ], md.edgeLand[ L ] + 1 );
		assert.ok( seen.every( ( f ) => typeof f === 'string' || ( f >= start && f <= end ) ) );
		assert.deepEqual( Array.from( player.world ), [ 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 ] );

	}

} );

test( 'the loop splice is shown at every wrap, in place of the frames around the junction', () => {

	const player = new GraphPlayer( pkg );
	const ls = pkg.manifest.motions[ 0 ].loop.splice;
	const seq = [];
	for ( let k = 0; k < 200; k ++ ) {

		player.step();
		seq.push( player.splice >= 0 ? `s${ player.splice }.${ player.spliceFrame }` : player.frame );

	}

	// m1 loop 20..109, n = 2: ... 106, 107, [108, 109, 20, 21 spliced], 22, 23 ...
	const at = seq.indexOf( 107 );
	assert.deepEqual( seq.slice( at, at + 6 ), [ 107, `s${ ls }.0`, `s${ ls }.1`, `s${ ls }.2`, `s${ ls }.3`, 22 ] );
	assert.equal( seq.filter( ( x ) => x === `s${ ls }.0` ).length, 2 ); // two wraps in 200 frames
	assert.ok( ! seq.includes( 108 ) && ! seq.includes( 20 ) );
	// the spliced frames are drawn from the splice block (skeleton), the cloud as the splice says
	player.reset( 'm1', 107 );
	player.step();
	assert.equal( player.jointRef.block, pkg.spliceBlock[ ls ] );
	assert.equal( player.jointRef.local, 0 );
	assert.equal( player.cloudRef.block, S( ls ).has_cloud ? pkg.spliceBlock[ ls ] : pkg.frameBlock[ 0 ][ S( ls ).replaced[ 0 ][ 1 ] ] );

} );

test( 'a request takes the transition that reaches the target soonest, plays its spliced frames in order, then continues in the target', () => {

	const player = new GraphPlayer( pkg );
	player.reset( 'm1', 50 ); // the first m1 -> m2 transition (from 50, first spliced frame replaces 49) has gone by
	const r = player.request( 'm2' );
	assert.ok( r.ok );
	assert.equal( r.transition, 1 ); // the next one forward: from_frame 95, its splice replaces 94, 95, lands in m2's loop
	assert.equal( r.firstFrames, 94 - 50 );
	assert.equal( r.frameWaitFrames, r.firstFrames + 2 ); // m2's frame 60 is its n-th spliced frame
	assert.equal( r.waitFrames, r.frameWaitFrames ); // 60 is inside m2's loop: reached there
	assert.ok( Math.abs( r.waitSeconds - r.waitFrames / 30 ) < 1e-9 );
	assert.deepEqual( r.route, [ 0, 1 ] );
	assert.deepEqual( r.transitions, [ 1 ] );
	const seq = run( player, 1 );
	const first = seq.findIndex( ( s ) => s.splice >= 0 );
	assert.equal( first + 1, r.firstFrames ); // the first spliced frame is the firstFrames-th frame shown
	assert.equal( seq[ first - 1 ].frame, 93 );
	const sp = T( 1 ).splice;
	assert.deepEqual( seq.slice( first, first + 4 ).map( ( s ) => [ s.splice, s.k, s.edge ] ), [ [ sp, 0, 1 ], [ sp, 1, 1 ], [ sp, 2, 1 ], [ sp, 3, 1 ] ] );
	const land = seq[ first + 4 ];
	assert.deepEqual( [ land.motion, land.frame ], [ 1, T( 1 ).to_frame + 2 ] );
	// this splice has no deformed cloud: the captured frames under it are shown with the spliced skeleton
	assert.equal( S( sp ).has_cloud, false );
	assert.equal( seq[ first ].joint.block, pkg.spliceBlock[ sp ] );
	assert.equal( seq[ first ].cloud.block, pkg.frameBlock[ 0 ][ 94 ] );
	assert.equal( seq[ first + 3 ].cloud.block, pkg.frameBlock[ 1 ][ T( 1 ).to_frame + 1 ] );
	assert.equal( seq[ first + 3 ].cloud.local, pkg.frameLocal[ 1 ][ T( 1 ).to_frame + 1 ] );

} );

test( 'landing before the target loop plays the landing frames, then loops the target; the wait counts until its loop', () => {

	const player = new GraphPlayer( pkg );
	player.reset( 'm1', 40 );
	const r = player.request( 'm2' );
	assert.equal( r.transition, 0 ); // from_frame 50 lands at m2 frame 10, before its loop (30..89)
	assert.equal( r.firstFrames, 49 - 40 );
	assert.equal( r.frameWaitFrames, r.firstFrames + 2 );
	assert.equal( r.waitFrames, r.firstFrames + 2 + ( 30 - 10 ) ); // then 10 .. 30 playing forward
	let reached = - 1;
	const seq = [];
	for ( let k = 1; k <= 200; k ++ ) {

		player.step();
		seq.push( { motion: player.motion, frame: player.frame, splice: player.splice, cloud: { ...player.cloudRef }, joint: { ...player.jointRef } } );
		if ( reached < 0 && inLoopOf( player, 1 ) ) reached = k;

	}

	assert.equal( reached, r.waitFrames );
	const land = seq.findIndex( ( s ) => s.motion === 1 && s.splice < 0 );
	assert.deepEqual( seq.slice( land, land + 4 ).map( ( s ) => s.frame ), [ 12, 13, 14, 15 ] );
	const md = player.model;
	const L = md.loopEdge( 1 );
	const frames = seq.map( ( s ) => s.frame );
	const wrap = frames.indexOf( md.edgeEntry[ L ] - 1, land );
	assert.equal( frames[ wrap + 1 ], md.edgeHalfWidth[ L ] === 0 ? 30 : - 1 );
	assert.ok( seq.every( ( s ) => s.cloud.block >= 0 && s.joint.block >= 0 ), 'every shown frame is in the package' );
	// a splice with a deformed cloud shows the splice block's own cloud
	const sp = seq.find( ( s ) => s.splice === T( 0 ).splice );
	assert.equal( sp.cloud.block, pkg.spliceBlock[ T( 0 ).splice ] );

} );

test( 'every transition is taken from some tap moment of its source', () => {

	const taken = new Set();
	const player = new GraphPlayer( pkg );
	const md = player.model;
	for ( let a = 0; a < md.motionCount; a ++ ) {

		for ( let b = 0; b < md.motionCount; b ++ ) {

			if ( a === b ) continue;
			for ( const [ f, r ] of md.taps( a ) ) {

				if ( r > 0 ) continue;
				player.reset( a, f );
				const q = player.request( b );
				if ( q.ok ) taken.add( q.transition );

			}

			for ( const u of md.tapWaits( a, b ).first ) if ( u >= 0 ) taken.add( u );

		}

	}

	assert.deepEqual( [ ...taken ].sort(), pkg.manifest.transitions.map( ( _, i ) => i ) );

} );

test( 'wait times equal the core switch-latency figures in the manifest (/2: to the first frame and to the loop)', () => {

	assert.equal( pkg.manifest.format, FORMAT, 'a /2 package: its switch_latency figures follow the /2 rules' );
	const lat = pkg.manifest.switch_latency;
	assert.equal( lat.length, 6 ); // every ordered pair of the three motions
	assert.ok( lat.some( ( l ) => ! l.direct ) );
	for ( const l of lat ) {

		const waits = requestWaits( pkg, l.from, l.to );
		const frameWaits = requestWaits( pkg, l.from, l.to, { frame: true } );
		const fin = waits.filter( Number.isFinite );
		const ffin = frameWaits.filter( Number.isFinite );
		assert.equal( fin.length / waits.length, l.reachable_share, `${ l.from }->${ l.to } reachable share` );
		assert.ok( Math.abs( median( ffin ) / pkg.fps - l.median_s ) < 1e-6, `${ l.from }->${ l.to } median ${ median( ffin ) / pkg.fps } vs ${ l.median_s }` );
		assert.ok( Math.abs( Math.max( ...ffin ) / pkg.fps - l.worst_s ) < 1e-6, `${ l.from }->${ l.to } worst` );
		assert.ok( Math.abs( median( fin ) / pkg.fps - l.loop_median_s ) < 1e-6, `${ l.from }->${ l.to } loop median ${ median( fin ) / pkg.fps } vs ${ l.loop_median_s }` );
		assert.ok( Math.abs( Math.max( ...fin ) / pkg.fps - l.loop_worst_s ) < 1e-6, `${ l.from }->${ l.to } loop worst` );

	}

} );

test( 'the announced waits are what playing takes, for tap moments of every pair', () => {

	const player = new GraphPlayer( pkg );
	const md = player.model;
	let checked = 0;
	for ( let a = 0; a < md.motionCount; a ++ ) {

		const taps = md.taps( a );
		for ( let b = 0; b < md.motionCount; b ++ ) {

			if ( a === b ) continue;
			const waits = requestWaits( pkg, a, b );
			for ( let i = 0; i < taps.length; i += 7 ) {

				const [ f, r ] = taps[ i ];
				if ( r > 0 ) continue;
				player.reset( a, f );
				const q = player.request( b );
				assert.equal( q.waitFrames, waits[ i ] );
				let first = - 1, frame = - 1, reached = - 1, arrived = - 1;
				player.onEvent = ( e ) => {

					if ( e.type === 'switch-start' && first < 0 ) first = e.frameCount;
					if ( e.type === 'arrive' ) arrived = e.frameCount;

				};
				for ( let k = 1; ( reached < 0 || arrived < 0 ) && k < 1000; k ++ ) {

					player.step();
					if ( frame < 0 && player.motion === b && standsFor( player ) >= 0 ) frame = k;
					if ( reached < 0 && inLoopOf( player, b ) ) reached = k;

				}

				player.onEvent = null;
				assert.deepEqual( [ first, frame, reached ], [ q.firstFrames, q.frameWaitFrames, q.waitFrames ], `${ a }@${ f } -> ${ b }` );
				// fulfilled at the end of the last transition: its span after its first frame
				const last = q.transitions[ q.transitions.length - 1 ];
				assert.equal( arrived, q.frameWaitFrames - md.edgeHalfWidth[ last ] + md.edgeSpan[ last ] );
				checked ++;

			}

		}

	}

	assert.ok( checked > 40 );

} );

test( 'without a direct transition the request is routed through other motions', () => {

	const player = new GraphPlayer( pkg );
	const r = player.request( 'm3' );
	assert.ok( r.ok );
	assert.deepEqual( r.route, [ 0, 1, 2 ] );
	assert.equal( r.transitions.length, 2 );
	assert.ok( r.waitFrames > r.firstFrames );
	assert.ok( player.canReach( 'm3' ) && player.canReach( 2 ) );
	const events = [];
	player.onEvent = ( e ) => events.push( e.type + ':' + e.motion );
	const seq = run( player, 2 );
	assert.ok( seq.some( ( s ) => s.motion === 1 ) );
	assert.deepEqual( events, [ 'switch-start:1', 'switch-start:2', 'arrive:2' ] );
	assert.equal( player.motion, 2 );

} );

test( 'a request for the motion being played (or, inside a transition, the one it leads to) cancels; cancel() too', () => {

	const player = new GraphPlayer( pkg );
	const r = player.request( 'm2' );
	assert.ok( player.pending && player.target === 1 && player.planned === r.transition );
	while ( player.edge !== r.transition ) player.step();
	assert.equal( player.heading, 1 );
	const again = player.request( 'm2' );
	assert.deepEqual( [ again.ok, again.waitFrames, again.transition ], [ true, 0, - 1 ] );
	assert.ok( ! player.pending );
	const events = [];
	player.onEvent = ( e ) => events.push( e.type );
	for ( let k = 0; k < 10; k ++ ) player.step();
	assert.equal( player.motion, 1 );
	assert.deepEqual( events, [] ); // no arrival: nobody is waiting for it
	player.request( 'm1' );
	assert.ok( player.pending && player.planned >= 0 && player.countdown > 0 );
	player.cancel();
	assert.ok( ! player.pending && player.planned === - 1 );

} );

test( 'countdown counts the steps until the planned transition\'s first frame', () => {

	const player = new GraphPlayer( pkg );
	player.reset( 'm1', 40 );
	const r = player.request( 'm2' );
	assert.equal( player.countdown, r.firstFrames );
	for ( let k = 1; k < r.firstFrames; k ++ ) {

		player.step();
		assert.equal( player.countdown, r.firstFrames - k );

	}

	player.step();
	assert.equal( player.edge, r.transition );
	assert.equal( player.planned, - 1 );

} );

test( 'floor alignment of a transition moves the figure from the n-th spliced frame on', () => {

	const m = JSON.parse( JSON.stringify( pkg.manifest ) );
	m.transitions[ 3 ].alignment = { angle: 0, translation: [ 0.5, 0, - 0.25 ], up_axis: 1, matrix: [ [ 1, 0, 0, 0.5 ], [ 0, 1, 0, 0 ], [ 0, 0, 1, - 0.25 ], [ 0, 0, 0, 1 ] ] };
	const p = new ViewerPackage( m );
	const player = new GraphPlayer( p );
	player.reset( 'm2', 30 );
	player.request( 'm3' );
	const xs = [];
	for ( let k = 0; k < 20; k ++ ) {

		player.step();
		xs.push( [ player.splice, player.spliceFrame, player.world[ 12 ], player.world[ 14 ] ] );

	}

	const i = xs.findIndex( ( x ) => x[ 0 ] === T( 3 ).splice );
	assert.deepEqual( xs[ i ].slice( 2 ), [ 0, 0 ] );
	assert.deepEqual( xs[ i + 1 ].slice( 2 ), [ 0, 0 ] );
	assert.deepEqual( xs[ i + 2 ].slice( 2 ), [ 0.5, - 0.25 ] );
	assert.deepEqual( xs[ 19 ].slice( 2 ), [ 0.5, - 0.25 ] );

} );

test( 'a loop with an alignment (a walk) carries the figure on at every pass, from its n-th spliced frame', () => {

	const m = JSON.parse( JSON.stringify( pkg.manifest ) );
	m.format = FORMAT; // /1 packages have no loop alignments
	const c = Math.cos( 0.1 ), s = Math.sin( 0.1 );
	m.motions[ 0 ].loop.alignment = { matrix: [ [ c, 0, s, 0.4 ], [ 0, 1, 0, 0 ], [ - s, 0, c, 0 ], [ 0, 0, 0, 1 ] ] };
	const player = new GraphPlayer( new ViewerPackage( m ) );
	const xs = [];
	for ( let k = 0; k < 200; k ++ ) {

		player.step();
		xs.push( [ player.edge, player.spliceFrame, player.world[ 12 ], player.world[ 14 ] ] );

	}

	const passes = xs.map( ( x, k ) => ( x[ 0 ] === - 2 && x[ 1 ] === 2 ? k : - 1 ) ).filter( ( k ) => k >= 0 );
	assert.equal( passes.length, 2 );
	assert.deepEqual( xs[ passes[ 0 ] - 1 ].slice( 2 ), [ 0, 0 ] );
	assert.ok( Math.abs( xs[ passes[ 0 ] ][ 2 ] - 0.4 ) < 1e-12 );
	// after two passes: W = A·A, its translation A's rotation applied to A's translation plus it
	assert.ok( Math.abs( xs[ 199 ][ 2 ] - ( 0.4 + c * 0.4 ) ) < 1e-12 && Math.abs( xs[ 199 ][ 3 ] - ( - s * 0.4 ) ) < 1e-12 );

} );

test( 'transitions whose blocks have not arrived are not taken yet; the loop plays the captured frames under its missing splice', () => {

	const partial = new ViewerPackage( pkg.manifest );
	pkg.manifest.blocks.forEach( ( b, i ) => {

		if ( b.holds.kind === 'motion' && b.holds.motion === 'm1' ) partial.setBlock( i, pkg.blocks[ i ].bytes );

	} );
	const player = new GraphPlayer( partial, { isAvailable: ( t ) => partial.transitionReady( t ) } );
	assert.ok( partial.motionReady( 0 ) && ! partial.motionReady( 1 ) );
	const r = player.request( 'm2' );
	assert.equal( r.ok, false );
	assert.ok( player.canReach( 'm2' ), 'reachable once loaded: the button stays enabled' );
	let spliced = 0;
	for ( let k = 0; k < 200; k ++ ) {

		player.step();
		assert.ok( player.jointRef.block >= 0 && player.cloudRef.block >= 0, `step ${ k }: nothing to draw` );
		if ( player.edge === - 2 ) {

			spliced ++;
			assert.equal( player.jointRef.block, partial.frameBlock[ 0 ][ S( pkg.manifest.motions[ 0 ].loop.splice ).replaced[ player.spliceFrame ][ 1 ] ] );

		}

	}

	assert.equal( player.motion, 0 ); // still looping m1
	assert.ok( spliced >= 4 && player.pending );
	pkg.manifest.blocks.forEach( ( b, i ) => {

		if ( ! partial.hasBlock( i ) ) partial.setBlock( i, pkg.blocks[ i ].bytes );

	} );
	run( player, 1 ); // arrives once everything is there (planned again on a later step)

} );

test( 'replan() switches to a quicker transition once its blocks have arrived', () => {

	let ready = false;
	const player = new GraphPlayer( pkg, { isAvailable: ( t ) => t !== 1 || ready } );
	player.reset( 'm1', 50 );
	const slow = player.request( 'm2' );
	assert.equal( slow.transition, 0 ); // t1 (the quick one from here) is not there yet: round the loop to t0
	player.step();
	ready = true;
	player.replan();
	assert.equal( player.planned, 1 );
	assert.equal( player.countdown, 94 - 51 );

} );

// ---------------------------------------------------------------- manifests

/** A manifest with no blocks (enough for the playback model). */
const bare = ( extra ) => ( { fps: 30, joint_names: [], quantisation: { position_bits: 8 }, blocks: [], splices: [], ...extra } );

test( 'a stored /1 package: n from the splices, start at the first loop, transitions leaving outside their source loop ignored', () => {

	const m1 = bare( {
		format: 'kinegraph.viewer/1',
		motions: [
			{ id: 'a', frames: 100, loop: { start: 20, end: 60, splice: 0 }, play: { start: 20, end: 60 } },
			{ id: 'b', frames: 80, loop: { start: 10, end: 50, splice: null }, play: { start: 10, end: 50 } },
		],
		transitions: [
			{ from: 'a', to: 'b', from_frame: 40, to_frame: 20, splice: 1 }, // entry 39: inside a's loop
			{ from: 'a', to: 'b', from_frame: 75, to_frame: 30, splice: 2 }, // entry 74: after the loop, not stored
			{ from: 'b', to: 'a', from_frame: 30, to_frame: 30, splice: null }, // n = 0
		],
		splices: [ { n: 2, replaced: [] }, { n: 2, replaced: [] }, { n: 3, replaced: [] } ],
	} );
	const md = modelFromManifest( m1 );
	assert.deepEqual( [ md.startMotion, md.startFrame ], [ 0, 20 ] );
	assert.deepEqual( Array.from( md.edgeHalfWidth ), [ 2, 3, 0, 2, 0 ] ); // transitions, then the loops
	assert.deepEqual( Array.from( md.ignored ), [ 0, 1, 0 ] );
	assert.deepEqual( Array.from( md.transitionsOut[ 0 ] ), [ 0 ] );
	assert.deepEqual( [ Array.from( md.lo ), Array.from( md.hi ) ], [ [ 20, 10 ], [ 60, 50 ] ] ); // the ignored edge widens nothing
	assert.equal( md.plan( 1, 0, 50 ).transition, 0 );

} );

test( 'a /2 manifest: per-edge n, start, loop alignment; a range other than the rules give is refused', () => {

	const m2 = bare( {
		format: FORMAT,
		start: { motion: 'b', frame: 12 },
		motions: [
			{ id: 'a', frames: 100, loop: { start: 20, end: 60, n: 1, splice: null, alignment: { matrix: [ [ 1, 0, 0, 0.3 ], [ 0, 1, 0, 0 ], [ 0, 0, 1, 0 ], [ 0, 0, 0, 1 ] ] } }, range: [ 20, 73 ] },
			{ id: 'b', frames: 80, loop: null, range: [ 12, 40 ] },
		],
		transitions: [
			{ from: 'a', to: 'b', from_frame: 75, to_frame: 30, n: 2, splice: null, alignment: null },
			{ from: 'b', to: 'a', from_frame: 40, to_frame: 30, n: 0, splice: null, alignment: null },
		],
	} );
	const md = modelFromManifest( m2 );
	assert.deepEqual( [ md.startMotion, md.startFrame ], [ 1, 12 ] );
	assert.deepEqual( Array.from( md.edgeHalfWidth ), [ 2, 0, 1, 0 ] );
	assert.equal( md.edgeMatrix[ md.loopEdge( 0 ) ][ 12 ], 0.3 ); // column-major: the translation is entry 12
	assert.deepEqual( Array.from( md.ignored ), [ 0, 0 ] ); // /2 stores what an edge leaving after the loop needs
	const player = new GraphPlayer( new ViewerPackage( m2 ) );
	assert.deepEqual( [ player.motion, player.frame ], [ 1, 12 ] );
	assert.ok( player.home === 0 && player.planned === 1, 'a motion without a loop heads home at once' );
	const wrong = JSON.parse( JSON.stringify( m2 ) );
	wrong.motions[ 1 ].range = [ 12, 41 ];
	assert.throws( () => new GraphPlayer( new ViewerPackage( wrong ) ), /motion b has range \[12,41\] but the playback rules give \[12, 40\]/ );
	assert.throws( () => new ViewerPackage( { ...m2, format: 'kinegraph.viewer/3' } ), /expected kinegraph.viewer\/2 or kinegraph.viewer\/1/ );

} );

test( 'colour runs decode frame by frame to the same colours as one index byte a point, and damage is refused', async () => {

	const { colorRunIndex, expandRunsFrame, expandPaletteRange } = await import( '../../../viewer/src/player.js' );
	const palette = Uint8Array.from( [ 10, 20, 30, 40, 50, 60, 70, 80, 90 ] );
	const index = [];
	const runs = [];
	for ( const [ k, n ] of [ [ 0, 3 ], [ 2, 200 ], [ 1, 1 ], [ 2, 17000 ], [ 0, 2 ] ] ) {

		for ( let i = 0; i < n; i ++ ) index.push( k );
		runs.push( k );
		for ( let v = n; ; v >>>= 7 ) {

			if ( v < 0x80 ) {

				runs.push( v );
				break;

			}

			runs.push( ( v & 0x7f ) | 0x80 );

		}

	}

	// frames cutting runs anywhere: inside a run, on a run's first point, an empty frame, the last point alone
	const offsets = Uint32Array.from( [ 0, 2, 3, 100, 100, 203, 204, 10000, 17203, 17205, 17206, 17206 ] );
	const frames = offsets.length - 1;
	const points = index.length;
	assert.equal( offsets[ frames ], points );
	const runBytes = Uint8Array.from( runs );
	const at = colorRunIndex( runBytes, offsets, frames, points );
	const idx = Uint8Array.from( index );
	for ( let f = 0; f < frames; f ++ ) {

		const n = offsets[ f + 1 ] - offsets[ f ];
		const got = expandRunsFrame( palette, runBytes, at.start[ f ], at.skip[ f ], n, new Uint8Array( 3 * n ) );
		assert.deepEqual( got, expandPaletteRange( palette, idx, offsets[ f ], n, new Uint8Array( 3 * n ) ), `frame ${ f }` );

	}

	assert.throws( () => colorRunIndex( Uint8Array.from( runs.slice( 0, - 1 ) ), offsets, frames, points ), /download it again/ );
	assert.throws( () => colorRunIndex( runBytes, offsets, frames, points - 1 ), /download it again/ );
	assert.throws( () => colorRunIndex( runBytes, offsets, frames, points + 1 ), /download it again/ );

} );

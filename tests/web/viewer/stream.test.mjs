// Blocks by need (issue 16, item 3): loadPackage with `order` (blockOrder) and a memory budget.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { folderFetch, wholeFixture } from './fixture.mjs';
import { loadPackage, GraphPlayer, blockOrder } from '../../../viewer/src/player.js';

const fixture = wholeFixture( { before, after } );

// a fetch that counts what was asked for
function counting( dir ) {

	const f = folderFetch( dir );
	const asked = [];
	return { asked, fetch: ( url ) => {

		asked.push( url.slice( url.lastIndexOf( '/' ) + 1 ) );
		return f( url );

	} };

}

test( 'the order lists every block once, the current motion first, and keeps what the figure is playing', () => {

	const player = new GraphPlayer( fixture.pkg );
	const { order, keep } = blockOrder( player );
	assert.equal( order.length, fixture.pkg.manifest.blocks.length );
	assert.equal( new Set( order ).size, order.length );
	const own = new Set( fixture.pkg.motionBlocks( player.motion ) );
	assert.ok( keep >= own.size );
	for ( const bi of own ) assert.ok( order.indexOf( bi ) < keep, `block ${ bi } of the current motion is kept` );
	// a request puts its route's blocks among the kept ones, before the other motions'
	const b = fixture.pkg.manifest.motions.findIndex( ( _, i ) => i !== player.motion && player.canReach( i ) );
	player.request( b );
	const after = blockOrder( player );
	for ( const bi of fixture.pkg.motionBlocks( b ) ) assert.ok( after.order.indexOf( bi ) < after.keep, `block ${ bi } of the motion asked for is kept` );

} );

test( 'a budget smaller than the package: only the blocks the figure needs are fetched, and a tap whose route fits is reached', async () => {

	const biggest = Math.max( ...fixture.pkg.blockMemory );
	// the blocks kept for the quickest tap from the start (its route and the start motion's)
	const p0 = new GraphPlayer( fixture.pkg );
	const b = fixture.pkg.manifest.motions.findIndex( ( _, i ) => i !== p0.motion && p0.canReach( i ) );
	p0.request( b );
	const k0 = blockOrder( p0 );
	const budget = k0.order.slice( 0, k0.keep ).reduce( ( sum, bi ) => sum + fixture.pkg.blockMemory[ bi ], 0 ) + biggest;
	assert.ok( budget < fixture.pkg.residentBytes, 'the fixture package is larger than the budget' );
	const { asked, fetch } = counting( fixture.fx.dir );
	let player = null;
	let pkg = null;
	let peak = 0;
	try {

		pkg = await loadPackage( 'pkg/', {
			fetch,
			budgetBytes: budget,
			onManifest: ( p ) => {

				pkg = p;
				player = new GraphPlayer( p, { isAvailable: ( ti ) => p.transitionReady( ti ) } );

			},
			order: () => blockOrder( player ),
			onBlock: ( i, p ) => {

				// over the budget only by the blocks the figure plays or is about to play (kept)
				const { order, keep } = blockOrder( player );
				const kept = order.slice( 0, keep ).reduce( ( sum, bi ) => sum + p.blockMemory[ bi ], 0 );
				peak = Math.max( peak, p.residentBytes - Math.max( 0, kept - budget ) );
				player.replan();

			},
		} );
		// the blocks the figure plays first (the start motion's, its loop's splice) came first
		const start = blockOrder( new GraphPlayer( fixture.pkg ) );
		const first = start.order.slice( 0, start.keep ).map( ( bi ) => fixture.pkg.manifest.blocks[ bi ].file );
		assert.equal( asked[ 0 ], 'manifest.json' );
		assert.deepEqual( new Set( asked.slice( 1, 1 + first.length ) ), new Set( first ) );
		assert.ok( pkg.motionReady( player.motion ) );
		assert.ok( pkg.seenCount < pkg.manifest.blocks.length, 'not the whole package' );
		let reached = false;
		player.onEvent = ( e ) => {

			if ( e.type === 'arrive' && e.motion === b ) reached = true;
			pkg.wake();

		};
		player.request( b );
		pkg.wake();
		for ( let steps = 0; ! reached; steps ++ ) {

			await new Promise( ( resolve ) => setImmediate( resolve ) ); // the fetches run between steps, as between frames
			player.step();
			assert.ok( player.cloudRef.block < 0 || pkg.hasBlock( player.cloudRef.block ), 'the frame shown is resident' );
			assert.ok( steps < 20000, `motion ${ b } reached` );

		}

		assert.ok( peak <= budget + biggest, `peak ${ peak } within the budget ${ budget } (+ one block on its way, + kept blocks beyond it)` );

	} finally {

		if ( pkg ) pkg.close();

	}

} );

test( 'when the order changes, blocks now needed later are evicted to make room and fetched again when needed again', async () => {

	const B = fixture.pkg.manifest.blocks.length;
	const biggest = Math.max( ...fixture.pkg.blockMemory );
	const budget = Math.ceil( fixture.pkg.residentBytes / 2 );
	const forward = { order: [ ...Array( B ).keys() ], keep: 1 };
	const backward = { order: [ ...Array( B ).keys() ].reverse(), keep: 1 };
	let current = forward;
	const evicted = [];
	const { asked, fetch } = counting( fixture.fx.dir );
	let pkg = null;
	let peak = 0;
	try {

		pkg = await loadPackage( 'pkg/', {
			fetch,
			budgetBytes: budget,
			onManifest: ( p ) => ( pkg = p ),
			order: () => current,
			onBlock: ( i, p ) => ( peak = Math.max( peak, p.residentBytes ) ),
			onEvict: ( i ) => evicted.push( i ),
		} );
		const firstHalf = [ ...Array( B ).keys() ].filter( ( i ) => pkg.hasBlock( i ) );
		assert.ok( firstHalf.length > 0 && firstHalf.length < B && firstHalf.every( ( i, k ) => i === k ), 'a prefix of the order' );
		current = backward;
		pkg.wake();
		for ( let k = 0; k < 1000 && ! pkg.hasBlock( B - 1 ); k ++ ) await new Promise( ( resolve ) => setImmediate( resolve ) );
		for ( let k = 0; k < 1000 && pkg.hasBlock( firstHalf[ firstHalf.length - 1 ] ); k ++ ) await new Promise( ( resolve ) => setImmediate( resolve ) );
		assert.ok( pkg.hasBlock( B - 1 ), 'the block now first arrived' );
		assert.ok( evicted.length > 0 && evicted.every( ( i ) => i < B - 1 ), 'blocks now last were evicted' );
		assert.ok( peak <= budget + biggest && pkg.residentBytes <= budget + biggest );
		const again = asked.length;
		current = forward;
		pkg.wake();
		for ( let k = 0; k < 1000 && ! pkg.hasBlock( 0 ); k ++ ) await new Promise( ( resolve ) => setImmediate( resolve ) );
		assert.ok( pkg.hasBlock( 0 ) );
		assert.ok( asked.length > again && asked.slice( again ).includes( fixture.pkg.manifest.blocks[ firstHalf[ firstHalf.length - 1 ] ].file ) || pkg.hasBlock( firstHalf[ 0 ] ) );

	} finally {

		if ( pkg ) pkg.close();

	}

} );

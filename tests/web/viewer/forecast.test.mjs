// A tap that outruns the network (issue 16): the viewer announces the switch with the wait for the
// route's blocks (viewer/src/switch-forecast.js), fetches those blocks first, and when they arrive
// as foreseen the figure shows the target at the announced step, not later.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { wholeFixture } from './fixture.mjs';
import { GraphPlayer, ViewerPackage, blockOrder } from '../../../viewer/src/player.js';
import { SwitchForecast } from '../../../viewer/src/switch-forecast.js';

const fixture = wholeFixture( { before, after } );

// a package holding only the start motion's blocks (what a tablet has right after the first frames),
// the network measured at `rate` bytes a second over `bytes` fetched
function partial( rate, bytes = 1e6 ) {

	const p = new ViewerPackage( fixture.pkg.manifest );
	const start = new GraphPlayer( p ).motion;
	for ( const bi of p.motionBlocks( start ) ) p.setBlock( bi, fixture.pkg.blocks[ bi ].bytes );
	p.download.bytes = bytes;
	p.download.busyMs = 1000 * bytes / rate;
	p.download.ring.set( [ p.download.busyMs, bytes ] );
	p.download.count = 1;
	return p;

}

test( 'the announcement holds when the blocks arrive as foreseen, at any rate and from any motion asked for', () => {

	let checked = 0;
	for ( const rate of [ 2e5, 1e6, 5e6 ] ) {

		const probe = new GraphPlayer( partial( rate ) );
		for ( let b = 0; b < probe.model.motionCount; b ++ ) {

			const pkg = partial( rate );
			const player = new GraphPlayer( pkg, { isAvailable: ( ti ) => pkg.transitionReady( ti ) } );
			if ( b === player.motion || ! player.canReach( b ) ) continue;
			for ( let k = 0; k < 7; k ++ ) player.step(); // a tap at some moment of the loop
			const r = player.request( b );
			if ( r.ok ) continue; // its route is here already
			const forecast = new SwitchForecast( pkg );
			const frames = forecast.announce( player, b, 0 );
			assert.ok( frames > 0 && forecast.awaited.length > 0, `a forecast for ${ b }` );
			// the awaited blocks come right after what the figure is playing, before other routes
			const { order, keep } = blockOrder( player, forecast.awaited );
			for ( const bi of forecast.awaited ) assert.ok( order.indexOf( bi ) < keep, `awaited block ${ bi } is fetched first and kept` );
			// the blocks arrive when foreseen: the figure plays on without a plan until then
			const steps = Math.ceil( forecast.blockSeconds * player.fps );
			let shown = - 1;
			for ( let s = 1; s <= frames + 1000 && shown < 0; s ++ ) {

				if ( s === steps + 1 ) {

					for ( const bi of forecast.awaited ) pkg.setBlock( bi, fixture.pkg.blocks[ bi ].bytes );
					player.replan();

				}

				player.step();
				// the target's first frame (the requests' frameWait): from an edge's n-th spliced frame on
				// the figure is the target's, or its captured frames
				const e = player.currentEdge;
				if ( player.motion === b && ( player.frame >= 0 || ( e >= 0 && player.spliceFrame >= player.model.edgeHalfWidth[ e ] ) ) ) shown = s;

			}

			assert.ok( shown > 0, `motion ${ b } was reached` );
			assert.equal( shown, frames, `at ${ rate } B/s motion ${ b } showed after ${ shown } steps, ${ frames } announced` );
			assert.ok( shown >= steps, 'not before its blocks' );
			checked ++;

		}

	}

	assert.ok( checked >= 3, `${ checked } forecasts checked` );

} );

test( 'no forecast without a measured network or without a route', () => {

	const pkg = partial( 1e6 );
	pkg.download.count = 0;
	const player = new GraphPlayer( pkg, { isAvailable: ( ti ) => pkg.transitionReady( ti ) } );
	const b = [ ...Array( player.model.motionCount ).keys() ].find( ( i ) => i !== player.motion && player.canReach( i ) && ! player.request( i ).ok );
	assert.ok( b !== undefined );
	const forecast = new SwitchForecast( pkg );
	assert.equal( forecast.announce( player, b, 0 ), - 1 );
	assert.equal( forecast.awaited, null );
	assert.equal( forecast.remaining( b, 10 ), null );

} );

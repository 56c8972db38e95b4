// The player on a package of a real build (kinegraph.motion.pipeline.build_graph of the demo
// skeletons): its waits are the core's switch-latency figures for every ordered pair, and
// playing shows only frames the package holds.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { makeFixture, folderFetch } from './fixture.mjs';
import { loadPackage, GraphPlayer, FORMAT } from '../../../viewer/src/player.js';
import { requestWaits, median } from './playback-helpers.mjs';

let fx;
let pkg;

before( async () => {

	fx = makeFixture( 0, [ '--pipeline' ] );
	pkg = await loadPackage( 'pkg/', { fetch: folderFetch( fx.dir ) } );

} );

after( () => fx && fx.cleanup() );

test( 'waits equal the core switch latency of a real build, to the first frame and to the loop (graph.json rounds to 1e-6 s)', () => {

	assert.equal( pkg.manifest.format, FORMAT, 'a /2 package: its switch_latency figures follow the /2 rules' );
	const lat = pkg.manifest.switch_latency;
	const M = pkg.manifest.motions.length;
	assert.equal( lat.length, M * ( M - 1 ) );
	let checked = 0;
	for ( const l of lat ) {

		const waits = requestWaits( pkg, l.from, l.to );
		const frameWaits = requestWaits( pkg, l.from, l.to, { frame: true } ).filter( Number.isFinite );
		const fin = waits.filter( Number.isFinite );
		assert.ok( Math.abs( fin.length / waits.length - l.reachable_share ) < 1e-6, `${ l.from }->${ l.to } reachable` );
		if ( l.median_s === null ) continue;
		assert.ok( Math.abs( median( frameWaits ) / pkg.fps - l.median_s ) < 1e-6, `${ l.from }->${ l.to } median ${ median( frameWaits ) / pkg.fps } vs ${ l.median_s }` );
		assert.ok( Math.abs( Math.max( ...frameWaits ) / pkg.fps - l.worst_s ) < 1e-6, `${ l.from }->${ l.to } worst` );
		if ( l.loop_median_s !== null ) {

			assert.ok( Math.abs( median( fin ) / pkg.fps - l.loop_median_s ) < 1e-6, `${ l.from }->${ l.to } loop median ${ median( fin ) / pkg.fps } vs ${ l.loop_median_s }` );
			assert.ok( Math.abs( Math.max( ...fin ) / pkg.fps - l.loop_worst_s ) < 1e-6, `${ l.from }->${ l.to } loop worst` );

		}

		checked ++;

	}

	assert.ok( checked >= 2 );

} );

test( 'a real build plays skeleton-only frames through every loop splice without leaving the stored frames', () => {

	const player = new GraphPlayer( pkg );
	let splices = 0;
	for ( let k = 0; k < 2000; k ++ ) {

		player.step();
		if ( player.splice >= 0 && player.spliceFrame === 0 ) splices ++;
		assert.ok( player.jointRef.block >= 0, `frame ${ player.motion }:${ player.frame } is not in the package` );

	}

	assert.ok( splices >= 2 );

} );

test( 'a tour of every motion of a real build shows only frames the package holds, and arrives each time', () => {

	const player = new GraphPlayer( pkg );
	const M = pkg.manifest.motions.length;
	let arrivals = 0;
	player.onEvent = ( e ) => {

		if ( e.type === 'arrive' ) arrivals ++;

	};
	let asked = 0;
	for ( let round = 0; round < 2; round ++ ) {

		for ( let b = 0; b < M; b ++ ) {

			if ( b === player.heading || ! player.canReach( b ) ) continue;
			const r = player.request( b );
			assert.ok( r.ok, `${ b } reachable but no plan` );
			asked ++;
			for ( let k = 0; player.pending; k ++ ) {

				assert.ok( k < 5000, `no arrival at ${ b }` );
				player.step();
				const shown = `${ player.motion }:${ player.frame } (edge ${ player.edge }, k ${ player.spliceFrame })`;
				assert.ok( player.jointRef.block >= 0 && player.cloudRef.block >= 0, `${ shown } is not in the package` );

			}

		}

	}

	assert.ok( asked >= M && arrivals === asked, `${ arrivals } arrivals for ${ asked } requests` );

} );

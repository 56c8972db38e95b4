// Which blocks of a package the player may show soonest: the order a streaming loader fetches
// them in and evicts them against (block-loader.js `loadPackage` with `order`).

/**
 * The package's blocks by how soon `player` may show them (issue 16): the transition being
 * played (its splice, the frames it replaces without its own clouds, its target's blocks), the
 * current motion's blocks from the one shown onwards, the quickest route to a motion asked for
 * (the planned route first, then the blocks `awaited` by an announcement made while they were
 * not here: switch-forecast.js) — these `keep` blocks are never evicted — then, motion by motion in
 * the order a tap would reach them soonest, the blocks along each one's quickest route, then the
 * rest. Reads the player's state; changes nothing.
 *
 * @returns {{ order: number[], keep: number }}
 */
export function blockOrder( player, awaited = null ) {

	const pkg = player.pkg;
	const m = pkg.manifest;
	const md = player.model;
	const B = m.blocks.length;
	const T = md.transitionCount;
	const seen = new Uint8Array( B );
	const order = [];
	const push = ( bi ) => {

		if ( bi >= 0 && ! seen[ bi ] ) {

			seen[ bi ] = 1;
			order.push( bi );

		}

	};

	const pushMotion = ( mi, from = 0 ) => {

		const list = pkg.motionBlocks( mi );
		let start = 0;
		while ( start < list.length && m.blocks[ list[ start ] ].holds.first + m.blocks[ list[ start ] ].holds.count <= from ) start ++;
		for ( let k = 0; k < list.length; k ++ ) push( list[ ( start + k ) % list.length ] );

	};

	const pushTransition = ( ti ) => {

		const t = m.transitions[ ti ];
		if ( t.splice !== null && t.splice !== undefined ) {

			push( pkg.spliceBlock[ t.splice ] );
			const sp = m.splices[ t.splice ];
			if ( ! sp.has_cloud ) for ( const [ id, f ] of sp.replaced ) push( pkg.frameBlock[ pkg.motionIndex.get( id ) ][ f ] );

		}

		pushMotion( pkg.motionIndex.get( t.to ), t.to_frame );

	};

	const pushLoop = ( mi ) => {

		const lp = m.motions[ mi ].loop;
		if ( lp && lp.splice !== null && lp.splice !== undefined ) push( pkg.spliceBlock[ lp.splice ] );

	};

	const e = player.currentEdge;
	if ( ! player.standing && e >= 0 && e < T ) pushTransition( e );
	const here = player.motion;
	const frame = player.frame >= 0 ? player.frame : player.standFrame;
	pushLoop( here );
	pushMotion( here, frame );
	player.updateAnchor();
	const a = [ player.anchorMotion, player.anchorFrame, player.anchorAhead ];
	if ( player.planned >= 0 && player.planned < T ) pushTransition( player.planned );
	if ( awaited ) for ( const bi of awaited ) push( bi ); // the route a tap that outran the network was promised
	const goal = player.target >= 0 ? player.target : player.home;
	if ( goal >= 0 && goal !== here ) {

		const p = md.plan( goal, a[ 0 ], a[ 1 ], a[ 2 ], null );
		if ( p ) for ( const ti of p.route ) {

			if ( ti < T ) pushTransition( ti );

		}

	}

	const keep = order.length;
	// the routes a tap can start: the motions by how soon a tap would reach them
	const plans = [];
	for ( let b = 0; b < md.motionCount; b ++ ) {

		if ( b === here ) continue;
		const p = md.plan( b, a[ 0 ], a[ 1 ], a[ 2 ], null );
		if ( p ) plans.push( [ p.frameWait, p.route ] );

	}

	plans.sort( ( x, y ) => x[ 0 ] - y[ 0 ] );
	for ( const [ , route ] of plans ) for ( const ti of route ) if ( ti < T ) pushTransition( ti );
	for ( let b = 0; b < md.motionCount; b ++ ) pushLoop( b );
	for ( let bi = 0; bi < B; bi ++ ) push( bi );
	return { order, keep };

}

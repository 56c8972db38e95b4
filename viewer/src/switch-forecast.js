// When a tap outruns the network: an announcement of when the figure will show the motion asked
// for that counts the wait for the blocks of its route (issue 16), so that what the viewer says
// holds. It is a forecast, not a margin: nothing is added to make it look safe.
//
// The route is the quickest one as if every block were here; its missing blocks are fetched
// first (blockOrder's `awaited`). They arrive after (bytes still to come before the last of them
// in the loader's order, and of the blocks on their way) / (the rate the last blocks arrived at)
// seconds; meanwhile the player plays on as it does without a plan (a shadow player steps the
// same way), and from where it will then stand it takes the quickest route whose blocks will be
// here. Announced: those steps plus that route's wait to the target's first frame.

import { GraphPlayer } from './graph-player.js';
import { blockOrder } from './block-order.js';

// the blocks transition ti needs to be played (ViewerPackage.transitionReady): its splice, the
// captured frames under a splice without clouds, every block of its target motion
function transitionBlocks( pkg, ti, out ) {

	const m = pkg.manifest;
	const t = m.transitions[ ti ];
	if ( t.splice !== null && t.splice !== undefined ) {

		out.push( pkg.spliceBlock[ t.splice ] );
		const sp = m.splices[ t.splice ];
		if ( ! sp.has_cloud ) for ( const [ id, f ] of sp.replaced ) out.push( pkg.frameBlock[ pkg.motionIndex.get( id ) ][ f ] );

	}

	out.push( ...pkg.motionBlocks( pkg.motionIndex.get( t.to ) ) );
	return out;

}

// the player's state as it plays on (everything step() reads and writes; not the render refs)
const STATE = [ 'motion', 'frame', 'edge', 'spliceFrame', 'splice', 'currentEdge', 'standing', 'standMotion', 'standFrame',
	'target', 'home', 'planned', 'countdown', 'lastLooped', 'frameCount', 'anchorMotion', 'anchorFrame', 'anchorAhead' ];

export class SwitchForecast {

	constructor( pkg ) {

		this.pkg = pkg;
		this.shadow = null; // a player that never finds a route available: it plays on as one waiting for blocks
		this.target = - 1;
		this.awaited = null; // block indices the announcement waits for (fetched first)
		this.frames = 0; // announced steps from `at` until the target's first frame
		this.at = 0; // the viewer's framesPlayed when announced
		this.blockSeconds = 0; // of which the forecast wait for the blocks

	}

	clear() {

		this.target = - 1;
		this.awaited = null;

	}

	/**
	 * Announce the switch to `target` that `player` could not plan yet (its route's blocks are not
	 * here); `framesPlayed` is the viewer's clock. Returns the announced steps, or -1 when there is
	 * no route at all or nothing measured about the network yet (then nothing is announced).
	 */
	announce( player, target, framesPlayed ) {

		const pkg = this.pkg;
		const md = player.model;
		const T = md.transitionCount;
		this.clear();
		player.updateAnchor();
		const first = md.plan( target, player.anchorMotion, player.anchorFrame, player.anchorAhead, null );
		const rate = pkg.downloadRate();
		if ( ! first || ! ( rate > 0 ) ) return - 1;
		const need = [];
		for ( const ti of first.route ) if ( ti < T ) transitionBlocks( pkg, ti, need );
		const awaited = [ ...new Set( need ) ].filter( ( bi ) => bi >= 0 && ! pkg.hasBlock( bi ) );
		this.awaited = awaited;
		// bytes to come until the last awaited block is in, in the order the loader will fetch them
		const { order } = blockOrder( player, awaited );
		const last = awaited.reduce( ( most, bi ) => Math.max( most, order.indexOf( bi ) ), - 1 );
		let bytes = 0;
		for ( let k = 0; k <= last; k ++ ) if ( ! pkg.hasBlock( order[ k ] ) ) bytes += pkg.manifest.blocks[ order[ k ] ].bytes;
		// and the blocks on their way for other reasons hold the fetchers (how far they are is not known)
		for ( let k = last + 1; k < order.length; k ++ ) if ( pkg.flying[ order[ k ] ] ) bytes += pkg.manifest.blocks[ order[ k ] ].bytes;
		this.blockSeconds = bytes / rate;
		const steps = Math.ceil( this.blockSeconds * player.fps );

		// where the player will stand then: it plays on without a plan
		if ( ! this.shadow ) this.shadow = new GraphPlayer( pkg, { isAvailable: () => false } );
		const sh = this.shadow;
		for ( const k of STATE ) sh[ k ] = player[ k ];
		sh.world.set( player.world );
		for ( let k = 0; k < steps; k ++ ) sh.step();
		sh.updateAnchor();
		// then: the quickest route whose blocks will be here (here now, or awaited)
		const coming = new Uint8Array( pkg.manifest.blocks.length );
		for ( const bi of awaited ) coming[ bi ] = 1;
		const ready = new Map();
		const available = ( ti ) => {

			if ( ! ready.has( ti ) ) ready.set( ti, pkg.transitionReady( ti ) || transitionBlocks( pkg, ti, [] ).every( ( bi ) => bi < 0 || pkg.hasBlock( bi ) || coming[ bi ] ) );
			return ready.get( ti );

		};
		const then = md.plan( target, sh.anchorMotion, sh.anchorFrame, sh.anchorAhead, available );
		if ( ! then ) {

			this.clear();
			return - 1;

		}

		this.target = target;
		this.frames = steps + then.frameWait;
		this.at = framesPlayed;
		return this.frames;

	}

	/** Steps still announced at `framesPlayed` (null: no announcement for `target`). */
	remaining( target, framesPlayed ) {

		return this.target === target && this.target >= 0 ? Math.max( 0, this.frames - ( framesPlayed - this.at ) ) : null;

	}

}

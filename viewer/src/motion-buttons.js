// The motion buttons and the switch status of the viewer: one button a motion (current, pending,
// loading, disabled with the reason why), and the status line that counts down the switch.

/**
 * Steps until the figure shows the first frame of the motion asked for, from the player's state
 * (not the request's answer less the frames played since: a plan made again when blocks arrive
 * may take a quicker route): the planned transition's countdown plus the steps from its first
 * frame to the target's along the route (PlaybackModel.stepsToReach); inside a transition of the
 * route, that figure less its frames shown. Right after a request it is frameWaitFrames. null: no
 * plan yet.
 */
export function framesToTarget( player ) {

	const md = player.model;
	const b = player.target;
	if ( b < 0 ) return null;
	if ( player.planned >= 0 ) return player.countdown + md.stepsToReach[ b ][ player.planned ];
	const e = player.currentEdge;
	if ( ! player.standing && e >= 0 && e < md.transitionCount && md.stepsToReach[ b ][ e ] < Infinity ) return Math.max( 0, md.stepsToReach[ b ][ e ] - player.spliceFrame );
	return null;

}

export class MotionButtons {

	/** `nav` holds the buttons, `status` is the status line; `t` the messages of the page's language. */
	constructor( nav, status, t ) {

		this.nav = nav;
		this.status = status;
		this.t = t;
		this.buttons = [];
		this.pendingName = '';

	}

	get length() {

		return this.buttons.length;

	}

	/** One button a motion of `pkg`, named from the share's `info.motions`; `onTap(index)`. */
	build( pkg, info, onTap ) {

		const names = new Map( ( info.motions || [] ).map( ( m ) => [ m.id, m.name ] ) );
		this.nav.textContent = '';
		this.buttons = pkg.manifest.motions.map( ( mo, i ) => {

			const b = document.createElement( 'button' );
			b.type = 'button';
			b.textContent = names.get( mo.id ) || mo.name || mo.id;
			b.dataset.motion = mo.id;
			b.addEventListener( 'click', () => onTap( i ) );
			this.nav.appendChild( b );
			return b;

		} );

	}

	name( i ) {

		return this.buttons[ i ].textContent;

	}

	/**
	 * Mark the buttons and say the switch in the status line (`state`: the viewer's state,
	 * updated; `forecast`: the announcement of a tap whose route is still loading, or null).
	 */
	update( player, pkg, state, forecast = null ) {

		const t = this.t;
		const here = player.heading;
		this.buttons.forEach( ( b, i ) => {

			b.classList.toggle( 'current', i === here && ! player.pending );
			b.classList.toggle( 'pending', player.pending && i === player.target );
			b.classList.toggle( 'loading', ! pkg.motionReady( i ) );
			b.setAttribute( 'aria-pressed', String( i === here ) );
			b.disabled = i !== here && ! player.canReach( i );
			// say why a motion cannot be asked for (a disabled button alone does not): still loading,
			// or no route from here yet (its transitions are loading) or at all (everything is here)
			const note = ! pkg.motionReady( i ) ? t.loadingMotion : b.disabled ? ( pkg.loadedCount < state.blocks ? t.notYet : t.notFromHere ) : '';
			if ( b.dataset.note !== note ) {

				if ( note ) b.dataset.note = note;
				else delete b.dataset.note;
				b.title = note;

			}

		} );
		if ( player.pending ) {

			let frames = framesToTarget( player );
			// no plan yet: the route's blocks are on their way (a tap outran the network): say so, with
			// the forecast when there is one
			state.waitingForBlocks = frames === null && player.planned < 0;
			if ( state.waitingForBlocks && forecast ) frames = forecast.remaining( player.target, state.framesPlayed );
			state.switchIn = frames === null ? null : { frames, framesPlayed: state.framesPlayed }; // what the status says, and when
			const s = frames === null ? null : frames / player.fps;
			const when = s !== null && s > 0.05 ? t.switching( this.pendingName, s ) : t.switchingNow( this.pendingName );
			this.status.textContent = state.waitingForBlocks ? `${ when } ${ t.loadingMotion }` : when;

		} else if ( state.phase === 'playing' ) {

			state.switchIn = null;
			this.status.textContent = '';

		}

	}

}

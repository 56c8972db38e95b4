// Kiosk behaviour of the viewer: the screen kept on while the figure plays, and the attract tour
// through the motions when nobody has touched the screen for a while.

/**
 * Screen Wake Lock while playing; paused or hidden, the screen may dim. The browser drops the
 * lock when the page is hidden; it is asked for again when it is shown. `state.wakeLock` says
 * 'held' | 'off' | 'unsupported' | 'refused'; `mayHold()` says whether the figure is playing.
 */
export class ScreenWakeLock {

	constructor( state, mayHold ) {

		this.state = state;
		this.mayHold = mayHold;
		this.lock = null;
		this.asking = false;
		document.addEventListener( 'visibilitychange', () => {

			if ( document.visibilityState === 'visible' ) this.hold();

		} );

	}

	async hold() {

		if ( ! ( 'wakeLock' in navigator ) ) {

			this.state.wakeLock = 'unsupported';
			return;

		}

		if ( this.lock || this.asking || ! this.mayHold() || document.visibilityState !== 'visible' ) return;
		this.asking = true;
		try {

			const lock = await navigator.wakeLock.request( 'screen' );
			if ( ! this.mayHold() || document.visibilityState !== 'visible' ) {

				lock.release().catch( () => {} );
				return;

			}

			this.lock = lock;
			this.state.wakeLock = 'held';
			lock.addEventListener( 'release', () => {

				if ( this.lock !== lock ) return;
				this.lock = null;
				this.state.wakeLock = 'off';

			} );

		} catch {

			this.state.wakeLock = 'refused'; // no permission, low battery, or not allowed here: playing goes on

		} finally {

			this.asking = false;

		}

	}

	release() {

		if ( ! this.lock ) return;
		const lock = this.lock;
		this.lock = null;
		this.state.wakeLock = 'off';
		lock.release().catch( () => {} );

	}

}

/**
 * Attract mode: after `state.attractAfterS` without a touch, the figure tours the motions through
 * the graph (each reachable motion in turn, shown `state.attractDwellS` once it has arrived); any
 * touch, key or wheel hands control back at once (a tap on a button then asks for that motion as
 * usual). `app` is the ViewerApp: its player, state, buttons, requestMotion and setPaused.
 */
export class AttractTour {

	constructor( app, notice ) {

		this.app = app;
		this.notice = notice; // the element saying "Touch the screen to choose a motion"
		this.lastTouch = performance.now();
		this.settled = - 1; // when the tour's last request arrived (-1: on its way)
		const touched = () => this.touched();
		for ( const type of [ 'pointerdown', 'touchstart', 'keydown', 'wheel' ] ) window.addEventListener( type, touched, { capture: true, passive: true } );

	}

	touched() {

		this.lastTouch = performance.now();
		if ( this.app.state.attract ) {

			this.app.state.attract = false;
			this.notice.hidden = true;

		}

	}

	/** Called every animation frame with performance.now(). */
	check( now ) {

		const { state, player } = this.app;
		if ( ! state.attract ) {

			if ( state.attractAfterS <= 0 || state.phase !== 'playing' || now - this.lastTouch < state.attractAfterS * 1000 ) return;
			state.attract = true;
			this.notice.hidden = false;
			if ( state.paused ) this.app.setPaused( false );
			this.settled = now - state.attractDwellS * 1000; // the first hop at once

		}

		if ( player.pending ) {

			this.settled = - 1;
			return;

		}

		if ( this.settled < 0 ) this.settled = now;
		if ( now - this.settled < state.attractDwellS * 1000 ) return;
		const n = this.app.buttons.length;
		const here = player.heading;
		for ( let k = 1; k < n; k ++ ) {

			const i = ( here + k ) % n;
			if ( ! player.canReach( i ) ) continue;
			this.app.requestMotion( i );
			state.attractRequests ++;
			this.settled = - 1;
			return;

		}

		this.settled = now; // nothing reachable yet (still loading): try again after a dwell

	}

}

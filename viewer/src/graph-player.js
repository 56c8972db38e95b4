// The motion-graph player: its state machine steps one shown frame at a time through the
// playback model (playback-model.js) and says which block and frame to draw. One algorithm (the
// /2 player, mirroring Python's motion/graph/player.py Player), so one file of about 500 lines.

import { ViewerPackage } from './viewer-package.js';
import { playbackModelOf } from './playback-model.js';

const INF = Infinity;

/**
 * The motion-graph player (the /2 rules; the tablet viewer and the editor's previews).
 *
 * Each `step()` shows one frame. Standing at (m, f) the next step (1) takes the planned
 * transition when its entry is f + 1, else (2) takes m's loop when its entry is f + 1 (unless
 * the plan leaves m later: the player then plays on past the loop), else (3) shows captured
 * f + 1 up to hi(m), else (4) cuts back to the loop start (lo(m) without a loop). An edge shows
 * its 2n spliced frames; from the n-th on the figure is in the target's coordinates and
 * `world ← world · alignment` (loops with an alignment too). `request(b)` plans the quickest
 * route to b (reaching b = showing the first frame of its loop); the player plans again at the
 * end of each transition and fulfils the request at the end of a transition into b. Without a
 * target, a motion without a loop heads home (the looped motion it stood in last, else the one
 * reached soonest).
 *
 * Options: `isAvailable(transition) -> bool` (a transition whose blocks are still loading is
 * skipped when planning; `replan()` when more has arrived, and a pending request without a plan
 * is planned again on later steps), `onEvent({ type, transition, motion, frameCount })`:
 * 'switch-start' when a transition's first frame is shown, 'arrive' when a visitor's request
 * is fulfilled (at the end of the transition into the target).
 *
 * After `step()` or `reset()` read `motion` (the motion of the captured frame shown, or the
 * edge's target inside an edge), `frame` (captured frame, -1 when a spliced frame is shown),
 * `edge` (transition index, -(m + 2) for motion m's loop, -1 none), `spliceFrame` (k, the
 * edge's spliced frame), `splice` (its splice index, -1 when a captured frame is shown), `world`
 * (Float64Array(16), column-major), and the render references `cloudRef` / `jointRef`
 * ({ block, local }). `step()` allocates nothing (but the event objects handed to `onEvent`):
 * the routes are precomputed per target, and plans (on requests, at the end of transitions, on
 * `replan()`, and each step while a request waits for its blocks) only scan the transitions out
 * of the current motion.
 */
export class GraphPlayer {

	constructor( pkg, options = {} ) {

		this.pkg = pkg instanceof ViewerPackage ? pkg : new ViewerPackage( pkg );
		this.manifest = this.pkg.manifest;
		this.fps = this.manifest.fps;
		this.model = playbackModelOf( this.pkg );
		this.isAvailable = options.isAvailable || null; // (transition index) -> bool
		this.onEvent = options.onEvent || null;
		this._drawingTables();
		this.world = new Float64Array( 16 );
		this._product = new Float64Array( 16 );
		this.cloudRef = { block: - 1, local: - 1 };
		this.jointRef = { block: - 1, local: - 1 };
		this.reset();

	}

	// where each spliced frame of each edge is drawn from (edge numbers as the model's)
	_drawingTables() {

		const md = this.model;
		const pkg = this.pkg;
		const m = this.manifest;
		const T = md.transitionCount;
		const E = T + md.motionCount;
		this.edgeSplice = new Int32Array( E ).fill( - 1 );
		this.edgeFrameStart = new Int32Array( E + 1 ); // edge e's spliced frames are rows edgeFrameStart[e] .. +2n-1
		for ( let e = 0; e < E; e ++ ) this.edgeFrameStart[ e + 1 ] = this.edgeFrameStart[ e ] + 2 * md.edgeHalfWidth[ e ];
		const rows = this.edgeFrameStart[ E ];
		this.splicedBlock = new Int32Array( rows ).fill( - 1 ); // the splice's block (its skeletons; its clouds with has_cloud)
		this.splicedCloud = new Uint8Array( rows ); // 1: the splice block holds this frame's deformed cloud
		this.capturedBlock = new Int32Array( rows ).fill( - 1 ); // the captured frame the spliced frame replaces
		this.capturedLocal = new Int32Array( rows ).fill( - 1 );
		const splices = m.splices || [];
		for ( let e = 0; e < E; e ++ ) {

			const n = md.edgeHalfWidth[ e ];
			if ( n === 0 ) continue;
			const owner = e < T ? m.transitions[ e ] : m.motions[ e - T ].loop;
			const s = owner.splice === null || owner.splice === undefined ? - 1 : owner.splice;
			const sp = s >= 0 ? splices[ s ] : null;
			if ( sp && sp.replaced.length !== 2 * n ) throw new Error( `splice ${ s } has ${ sp.replaced.length } frames, its edge shows ${ 2 * n }: the package is inconsistent` );
			this.edgeSplice[ e ] = sp ? s : - 1;
			for ( let k = 0; k < 2 * n; k ++ ) {

				const row = this.edgeFrameStart[ e ] + k;
				let rm, rf;
				if ( sp ) {

					rm = pkg.motionIndex.get( sp.replaced[ k ][ 0 ] );
					rf = sp.replaced[ k ][ 1 ];

				} else {

					rm = k < n ? md.edgeSource[ e ] : md.edgeTarget[ e ];
					rf = k < n ? md.edgeEntry[ e ] + k : md.edgeTo[ e ] + k - n;

				}

				if ( rm !== undefined && rf >= 0 && rf < md.frames[ rm ] ) {

					this.capturedBlock[ row ] = pkg.frameBlock[ rm ][ rf ];
					this.capturedLocal[ row ] = pkg.frameLocal[ rm ][ rf ];

				}

				if ( sp ) {

					this.splicedBlock[ row ] = pkg.spliceBlock[ s ];
					this.splicedCloud[ row ] = sp.has_cloud ? 1 : 0;

				}

			}

		}

	}

	/**
	 * Stand at `frame` of motion `mi` (index or id; default frame: its loop start, lo without a
	 * loop; no arguments: the package's start), world = identity, no request.
	 */
	reset( mi = null, frame = null ) {

		const md = this.model;
		if ( mi === null ) {

			mi = md.startMotion;
			frame = md.startFrame;

		} else {

			if ( typeof mi === 'string' ) mi = this.motionIdx( mi );
			if ( frame === null ) frame = md.hasLoop[ mi ] ? md.edgeTo[ md.loopEdge( mi ) ] : md.lo[ mi ];

		}

		this.motion = mi;
		this.frame = frame;
		this.edge = - 1;
		this.spliceFrame = 0;
		this.splice = - 1;
		this.currentEdge = - 1; // the model's number of the edge being shown (-1: a captured frame)
		this.standing = true; // false inside an edge (spliced frame k < 2n - 1 shown)
		this.standMotion = mi;
		this.standFrame = frame;
		this.world.fill( 0 );
		this.world[ 0 ] = this.world[ 5 ] = this.world[ 10 ] = this.world[ 15 ] = 1;
		this.target = - 1; // the motion a visitor asked for
		this.home = - 1; // the looped motion a motion without a loop heads for when idle
		this.planned = - 1; // the transition taken next
		this.countdown = 0; // steps until the planned transition's first frame
		this.lastLooped = md.hasLoop[ mi ] ? mi : - 1; // the motion with a loop stood in last
		this.frameCount = 0; // steps since reset
		// where plans start from (updateAnchor): standing motion and frame, steps until standing there
		this.anchorMotion = mi;
		this.anchorFrame = frame;
		this.anchorAhead = 0;
		this._idleHome();
		this._refs();

	}

	motionIdx( id ) {

		const i = this.pkg.motionIndex.get( id );
		if ( i === undefined ) throw new Error( `no motion ${ id } in this package` );
		return i;

	}

	/** True while a visitor's request is not fulfilled yet. */
	get pending() {

		return this.target >= 0;

	}

	/** The motion being played or, inside a transition, the one it leads to. */
	get heading() {

		const e = this.currentEdge;
		return ! this.standing && e >= 0 && e < this.model.transitionCount ? this.model.edgeTarget[ e ] : this.motion;

	}

	/** Set the anchor of plans (anchorMotion, anchorFrame, anchorAhead): standing at (m, f), or inside an edge r = span - k steps before standing at its land. */
	updateAnchor() {

		const md = this.model;
		if ( this.standing ) {

			this.anchorMotion = this.standMotion;
			this.anchorFrame = this.standFrame;
			this.anchorAhead = 0;

		} else {

			const e = this.currentEdge;
			this.anchorMotion = md.edgeTarget[ e ];
			this.anchorFrame = md.edgeLand[ e ];
			this.anchorAhead = md.edgeSpan[ e ] - this.spliceFrame;

		}

	}

	/** True when motion `mi` can be reached from here by some route (blocks still loading or not). */
	canReach( mi ) {

		if ( typeof mi === 'string' ) mi = this.motionIdx( mi );
		if ( mi === this.heading ) return true;
		this.updateAnchor();
		return this.model.best( mi, this.anchorMotion, this.anchorFrame, this.anchorAhead ) >= 0;

	}

	/**
	 * Ask for motion `id` (index or id). A request for the motion being played (inside a
	 * transition: the one it leads to) cancels any pending one.
	 *
	 * @returns {{ok: boolean, waitFrames: number, waitSeconds: number, firstFrames: number, frameWaitFrames: number,
	 *   transition: number, route: number[], transitions: number[]}}
	 *   waitFrames: steps until the target's loop (its first frame without a loop; the spec's
	 *   wait), waitSeconds the same in seconds; frameWaitFrames: until the target's first frame;
	 *   firstFrames: until the first transition's first frame; route: the motions passed
	 *   (indices, from here to the target), transitions: the route's transitions. ok false (and
	 *   -1s) when the motion cannot be reached from here, or not yet (its blocks are loading); the
	 *   request stays pending then.
	 */
	request( id ) {

		const mi = typeof id === 'string' ? this.motionIdx( id ) : id;
		if ( mi === this.heading ) {

			this.target = - 1;
			this.home = - 1;
			this.planned = - 1;
			this._idleHome();
			return { ok: true, waitFrames: 0, waitSeconds: 0, firstFrames: 0, frameWaitFrames: 0, transition: - 1, route: [ mi ], transitions: [] };

		}

		this.target = mi;
		this.home = - 1;
		this._plan();
		const p = this.planned >= 0 ? this.model.plan( mi, this.anchorMotion, this.anchorFrame, this.anchorAhead, this.isAvailable ) : null;
		if ( ! p ) return { ok: false, waitFrames: - 1, waitSeconds: - 1, firstFrames: - 1, frameWaitFrames: - 1, transition: - 1, route: [], transitions: [] };
		const md = this.model;
		return {
			ok: true,
			waitFrames: p.wait,
			waitSeconds: p.wait / this.fps,
			firstFrames: p.firstWait,
			frameWaitFrames: p.frameWait,
			transition: p.transition,
			route: [ md.edgeSource[ p.route[ 0 ] ], ...p.route.filter( ( k ) => ! md.isSkip( k ) ).map( ( k ) => md.edgeTarget[ k ] ) ],
			transitions: p.route,
		};

	}

	/** Plan again (when more of the package has arrived: transitions may have become available). */
	replan() {

		if ( this.target >= 0 || this.home >= 0 ) this._plan();
		else this._idleHome();

	}

	/** Cancel a pending request (keeps playing; a motion without a loop heads home). */
	cancel() {

		this.target = - 1;
		this.home = - 1;
		this.planned = - 1;
		this._idleHome();

	}

	_plan() {

		const goal = this.target >= 0 ? this.target : this.home;
		this.planned = - 1;
		if ( goal < 0 ) return;
		this.updateAnchor();
		const md = this.model;
		const u = md.best( goal, this.anchorMotion, this.anchorFrame, this.anchorAhead, this.isAvailable );
		if ( u >= 0 ) {

			this.planned = u;
			this.countdown = this.anchorAhead + md.wait( this.anchorMotion, this.anchorFrame, md.edgeEntry[ u ] );

		}

	}

	// standing in a motion without a loop and asked for nothing: plan the way home
	_idleHome() {

		const md = this.model;
		if ( this.target >= 0 || this.home >= 0 || ! this.standing || md.hasLoop[ this.standMotion ] ) return;
		const m = this.standMotion;
		const f = this.standFrame;
		let best = - 1;
		let bestTotal = INF;
		if ( this.lastLooped >= 0 && md.best( this.lastLooped, m, f, 0, this.isAvailable ) >= 0 ) best = this.lastLooped;
		if ( best < 0 ) {

			for ( let b = 0; b < md.motionCount; b ++ ) {

				if ( b === m || ! md.hasLoop[ b ] ) continue;
				if ( md.best( b, m, f, 0, this.isAvailable ) >= 0 && md.bestTotal < bestTotal ) {

					best = b;
					bestTotal = md.bestTotal;

				}

			}

		}

		if ( best >= 0 ) {

			this.home = best;
			this._plan();

		}

	}

	/** Advance one frame. Returns this (read motion/frame/edge/spliceFrame/cloudRef/jointRef/world). */
	step() {

		const md = this.model;
		this.frameCount ++;
		if ( ! this.standing ) { // inside an edge

			if ( this.planned >= 0 ) this.countdown --;
			const e = this.currentEdge;
			const n = md.edgeHalfWidth[ e ];
			this.spliceFrame ++;
			if ( this.spliceFrame === n ) this._align( e );
			if ( this.spliceFrame === 2 * n - 1 ) this._standAfter( e );
			this._refs();
			return this;

		}

		const m = this.standMotion;
		const f = this.standFrame;
		if ( this.target >= 0 && this.planned < 0 ) this._plan(); // a plan may have become possible (blocks)
		if ( this.planned >= 0 ) this.countdown --;
		const u = this.planned;
		const leaves = u >= 0 && md.edgeSource[ u ] === m;
		const loop = md.loopEdge( m );
		if ( leaves && md.edgeEntry[ u ] === f + 1 ) {

			this._take( u );

		} else if ( loop >= 0 && md.edgeEntry[ loop ] === f + 1 && ! ( leaves && md.edgeEntry[ u ] > f + 1 ) ) {

			this._take( loop );

		} else if ( f + 1 <= md.hi[ m ] ) {

			this._show( m, f + 1 );

		} else {

			this._show( m, loop >= 0 ? md.edgeTo[ loop ] : md.lo[ m ] );
			this._idleHome(); // back at lo, a motion without a loop may now wait for an exit it had passed

		}

		this._refs();
		return this;

	}

	_show( m, f ) {

		this.motion = m;
		this.frame = f;
		this.edge = - 1;
		this.spliceFrame = 0;
		this.splice = - 1;
		this.currentEdge = - 1;
		this.standing = true;
		this.standMotion = m;
		this.standFrame = f;
		if ( this.model.hasLoop[ m ] ) this.lastLooped = m;

	}

	_take( e ) {

		const md = this.model;
		const T = md.transitionCount;
		if ( e < T ) {

			this.planned = - 1;
			this._emit( 'switch-start', e );

		}

		this.currentEdge = e;
		this.edge = e < T ? e : - ( e - T + 2 );
		this.spliceFrame = 0;
		this.frame = - 1;
		this.splice = this.edgeSplice[ e ];
		this.motion = md.edgeTarget[ e ];
		this.standing = false;
		if ( md.edgeHalfWidth[ e ] === 0 ) {

			this._align( e );
			this.frame = md.edgeTo[ e ];
			this._standAfter( e );

		}

	}

	_standAfter( e ) {

		const md = this.model;
		const b = md.edgeTarget[ e ];
		this.standing = true;
		this.standMotion = b;
		this.standFrame = md.edgeLand[ e ];
		if ( md.hasLoop[ b ] ) this.lastLooped = b;
		if ( e < md.transitionCount ) { // the end of a transition (a skip too: the plan goes on from where it lands)

			const arrived = md.arrives( e, b );
			if ( this.target === b && arrived ) {

				this.target = - 1;
				this._emit( 'arrive', e );

			}

			if ( this.home === b && arrived ) this.home = - 1;
			if ( this.target >= 0 || this.home >= 0 ) {

				this._plan();

			} else {

				this.planned = - 1;
				this._idleHome();

			}

		}

	}

	// world = world * alignment(e): the edge target's coordinates mapped into its source's
	_align( e ) {

		const a = this.model.edgeMatrix[ e ];
		if ( ! a ) return;
		const w = this.world;
		const o = this._product;
		for ( let c = 0; c < 4; c ++ ) for ( let r = 0; r < 4; r ++ ) {

			let v = 0;
			for ( let k = 0; k < 4; k ++ ) v += w[ k * 4 + r ] * a[ c * 4 + k ];
			o[ c * 4 + r ] = v;

		}

		w.set( o );

	}

	// cloudRef / jointRef of the shown frame. A spliced frame is drawn from its splice's block
	// (skeleton; cloud too when the splice has deformed clouds, else the captured frame it
	// replaces); while that block has not arrived, or for an edge without a splice, the captured
	// frame it replaces is shown whole (same timing, no spliced pose).
	_refs() {

		const pkg = this.pkg;
		if ( this.frame >= 0 ) {

			this.cloudRef.block = this.jointRef.block = pkg.frameBlock[ this.motion ][ this.frame ];
			this.cloudRef.local = this.jointRef.local = pkg.frameLocal[ this.motion ][ this.frame ];
			return;

		}

		const k = this.spliceFrame;
		const row = this.edgeFrameStart[ this.currentEdge ] + k;
		const sb = this.splicedBlock[ row ];
		if ( sb >= 0 && pkg.blocks[ sb ] !== null ) {

			this.jointRef.block = sb;
			this.jointRef.local = k;
			this.cloudRef.block = this.splicedCloud[ row ] ? sb : this.capturedBlock[ row ];
			this.cloudRef.local = this.splicedCloud[ row ] ? k : this.capturedLocal[ row ];

		} else {

			this.cloudRef.block = this.jointRef.block = this.capturedBlock[ row ];
			this.cloudRef.local = this.jointRef.local = this.capturedLocal[ row ];

		}

	}

	_emit( type, transition ) {

		if ( this.onEvent ) this.onEvent( { type, transition, motion: this.model.edgeTarget[ transition ], frameCount: this.frameCount } );

	}

}

// The /2 playback model: waits, plans and routes of the motion graph (one algorithm, the Python
// reference mirrored line by line; MinHeap in min-heap.js), and the model of a viewer manifest.

import { FORMAT_1 } from './codec.js';
import { MinHeap } from './min-heap.js';

// ---------------------------------------------------------------------------------- playback
//
// The /2 playback rules (backend/docs/graph-json.md "Playback (format /2)"), implemented once in
// Python (backend/kinegraph/motion/graph/playback.py: PlaybackModel; player.py: Player) and once here, mirroring it
// line by line; tests/golden/playback_cases.json (made from real builds) keeps the two identical.
//
// An edge E (a loop or a transition) goes from frame p of motion a to frame q1 of motion b with
// splice half-width n >= 0. Taking it shows 2n spliced frames in place of a's p-n+1..p and b's
// q1..q1+n-1, then continues with b's captured frame q1+n.
//   entry(E) = p - n + 1        the source frame its first shown frame stands in for
//   land(E)  = q1 + n - 1       (q1 when n = 0) where the player stands when its frames are done
//   span(E)  = max(2n - 1, 0)   steps from its first shown frame until then
// "Standing at (m, f)": the player has just shown m's frame f (or the last frame of an edge that
// lands there). Every step shows one frame; all waits are whole numbers of steps.

const INF = Infinity;

/**
 * Waits, plans and routes of the /2 playback rules for one graph (pure: numbers in, numbers out).
 *
 * Edges are numbered as in Python's model: transitions 0..T-1 in manifest order, then motion m's
 * loop as edge T + m (`loopEdge(m)`); the per-edge arrays below have T + M entries (-1 where a
 * motion has no loop).
 *
 * @param {object} graph
 *   frames: frame count per motion;
 *   loops: per motion null or { start, end, n, matrix } (the loop edge end -> start);
 *   transitions: [{ source, target, fromFrame, toFrame, n, matrix, ignored }] (motion indices;
 *     `ignored`: left out of the graph, e.g. a /1 package does not store its frames);
 *   start: { motion, frame } or null (default: the loop start of the first motion with a loop,
 *     else frame 0 of motion 0).
 *   `matrix` is a floor alignment, 4x4 row-major nested arrays (target into source coordinates),
 *   or null; the model keeps it column-major for the player (`edgeMatrix`).
 */
export class PlaybackModel {

	constructor( { frames, loops, transitions, start = null } ) {

		const M = frames.length;
		const T = transitions.length;
		if ( loops.length !== M ) throw new Error( `${ loops.length } loops for ${ M } motions; give one (or null) per motion` );
		this.motionCount = M;
		this.transitionCount = T;
		this.frames = Int32Array.from( frames );
		const E = T + M;
		this.edgeSource = new Int32Array( E ).fill( - 1 );
		this.edgeTarget = new Int32Array( E ).fill( - 1 );
		this.edgeFrom = new Int32Array( E ).fill( - 1 ); // p: the transition's from_frame, the loop's end
		this.edgeTo = new Int32Array( E ).fill( - 1 ); // q1: the transition's to_frame, the loop's start
		this.edgeHalfWidth = new Int32Array( E ); // n
		this.edgeEntry = new Int32Array( E ).fill( - 1 );
		this.edgeLand = new Int32Array( E ).fill( - 1 );
		this.edgeSpan = new Int32Array( E );
		this.edgeMatrix = new Array( E ).fill( null ); // Float64Array(16) column-major, or null (identity)
		this.hasLoop = new Uint8Array( M );
		this.ignored = new Uint8Array( T );
		const set = ( e, a, p, b, q1, n, matrix ) => {

			if ( ! Number.isInteger( n ) || n < 0 ) throw new Error( `edge ${ e }: splice half-width ${ n } must be a whole number >= 0` );
			this.edgeSource[ e ] = a;
			this.edgeTarget[ e ] = b;
			this.edgeFrom[ e ] = p;
			this.edgeTo[ e ] = q1;
			this.edgeHalfWidth[ e ] = n;
			this.edgeEntry[ e ] = p - n + 1;
			this.edgeLand[ e ] = n > 0 ? q1 + n - 1 : q1;
			this.edgeSpan[ e ] = Math.max( 2 * n - 1, 0 );
			this.edgeMatrix[ e ] = matrix ? columnMajor( matrix ) : null;

		};

		loops.forEach( ( lp, i ) => {

			if ( ! lp ) return;
			if ( ! ( 0 <= lp.start && lp.start < lp.end && lp.end < this.frames[ i ] ) ) throw new Error( `loop of motion ${ i } must go from its end back to its start inside the motion, got ${ lp.start }..${ lp.end } of ${ this.frames[ i ] } frames` );
			set( T + i, i, lp.end, i, lp.start, lp.n, lp.matrix );
			this.hasLoop[ i ] = 1;

		} );
		transitions.forEach( ( t, k ) => {

			if ( ! ( t.source >= 0 && t.source < M && t.target >= 0 && t.target < M ) ) throw new Error( `transition ${ k } joins motions ${ t.source } -> ${ t.target }, not of the graph` );
			// within one motion a transition is a skip (graph-json.md "Skips"); to the next frame it would be no edge
			if ( t.source === t.target && t.toFrame === t.fromFrame + 1 ) throw new Error( `transition ${ k } of motion ${ t.source } goes from frame ${ t.fromFrame } to the next one: a skip must jump` );
			if ( ! ( t.fromFrame >= 0 && t.fromFrame < this.frames[ t.source ] && t.toFrame >= 0 && t.toFrame < this.frames[ t.target ] ) ) throw new Error( `transition ${ k } frames ${ t.fromFrame } -> ${ t.toFrame } lie outside the motions` );
			set( k, t.source, t.fromFrame, t.target, t.toFrame, t.n, t.matrix );
			if ( t.ignored ) this.ignored[ k ] = 1;

		} );

		// transitions out of / into each motion, ascending (ties go to the lowest index)
		const out = Array.from( { length: M }, () => [] );
		const into = Array.from( { length: M }, () => [] );
		for ( let k = 0; k < T; k ++ ) {

			if ( this.ignored[ k ] ) continue;
			out[ this.edgeSource[ k ] ].push( k );
			into[ this.edgeTarget[ k ] ].push( k );

		}

		this.transitionsOut = out.map( ( v ) => Int32Array.from( v ) );
		this.transitionsInto = into.map( ( v ) => Int32Array.from( v ) );

		if ( start ) {

			this.startMotion = start.motion;
			this.startFrame = start.frame;

		} else {

			const looped = this.hasLoop.indexOf( 1 );
			this.startMotion = looped >= 0 ? looped : 0;
			this.startFrame = looped >= 0 ? this.edgeTo[ T + looped ] : 0;

		}

		this._ranges();
		this.bestTotal = INF; // the sum of the last `best` call
		// per target b: least steps from each transition's first shown frame until b is reached,
		// i.e. b's first frame is shown (G_b of the spec), and the next transition of the route
		// after each one (-1: into b)
		this.stepsToReach = [];
		this.nextOnRoute = [];
		this.stepsToLoop = []; // steps until b's loop, along that route
		for ( let b = 0; b < M; b ++ ) this._routes( b );

	}

	/** Whether transition k reaches motion b from another motion (a skip of b stays in b). */
	arrives( k, b ) {

		return this.edgeTarget[ k ] === b && this.edgeSource[ k ] !== b;

	}

	/** Whether transition k jumps within its motion (a skip, graph-json.md "Skips"). */
	isSkip( k ) {

		return k >= 0 && k < this.transitionCount && this.edgeSource[ k ] === this.edgeTarget[ k ];

	}

	/** Edge number of motion m's loop (-1: none). */
	loopEdge( m ) {

		return this.hasLoop[ m ] ? this.transitionCount + m : - 1;

	}

	// lo(m), hi(m): the captured frames a player can ever show (docs "Shown range")
	_ranges() {

		const M = this.motionCount;
		const T = this.transitionCount;
		const lo = new Float64Array( M ).fill( INF );
		const hi = new Float64Array( M ).fill( - INF );
		const low = ( m, f ) => ( lo[ m ] = Math.min( lo[ m ], f ) );
		const high = ( m, f ) => ( hi[ m ] = Math.max( hi[ m ], f ) );
		for ( let m = 0; m < M; m ++ ) {

			if ( ! this.hasLoop[ m ] ) continue;
			low( m, this.edgeTo[ T + m ] );
			high( m, this.edgeFrom[ T + m ] );

		}

		for ( let k = 0; k < T; k ++ ) {

			if ( this.ignored[ k ] ) continue;
			low( this.edgeTarget[ k ], this.edgeTo[ k ] );
			high( this.edgeSource[ k ], this.edgeEntry[ k ] - 1 );
			high( this.edgeTarget[ k ], this.edgeLand[ k ] );

		}

		low( this.startMotion, this.startFrame );
		high( this.startMotion, this.startFrame );
		this.lo = Int32Array.from( lo, ( v ) => ( v === INF ? 0 : v ) );
		this.hi = Int32Array.from( hi, ( v, m ) => ( v === - INF ? this.frames[ m ] - 1 : Math.min( v, this.frames[ m ] - 1 ) ) );

	}

	/** Steps from standing at (m, f) until an edge with entry x in m shows its first frame (Infinity: never). */
	wait( m, f, x ) {

		if ( x >= f + 1 ) return x - f;
		const L = this.transitionCount + m;
		if ( this.hasLoop[ m ] && f + 1 <= this.edgeEntry[ L ] ) {

			// the player takes the loop before it could reach anything else
			return x >= this.edgeLand[ L ] + 1 ? x - f + this.edgeFrom[ L ] - this.edgeTo[ L ] + 1 : INF;

		}

		const cut = this.hasLoop[ m ] ? this.edgeTo[ L ] : this.lo[ m ]; // rule 4: on to hi, then a cut
		return x >= cut + 1 ? Math.max( this.hi[ m ], f ) - f + 1 + x - cut : INF;

	}

	/** Steps from transition k's first shown frame until its target's loop (its first frame without one): it lands and plays into the loop. */
	goal( k ) {

		const b = this.edgeTarget[ k ];
		let g = this.edgeHalfWidth[ k ];
		if ( this.hasLoop[ b ] ) {

			const L = this.transitionCount + b;
			const q1 = this.edgeTo[ k ];
			if ( q1 < this.edgeTo[ L ] ) g += this.edgeTo[ L ] - q1;
			else if ( q1 > this.edgeFrom[ L ] ) g += this.hi[ b ] - q1 + 1;

		}

		return g;

	}

	// Dijkstra backwards from the transitions into b: G_b, the route's next transition (the
	// lowest-index minimiser, as a plan made at the end of the transition chooses) and the steps
	// until b's loop along that route (Python: PlaybackModel._routes)
	_routes( b ) {

		const T = this.transitionCount;
		const g = new Float64Array( T ).fill( INF );
		const next = new Int32Array( T ).fill( - 1 );
		const done = new Uint8Array( T );
		const order = [];
		const heap = new MinHeap();
		for ( const k of this.transitionsInto[ b ] ) {

			if ( ! this.arrives( k, b ) ) continue; // a skip of b: taken only when already in b
			g[ k ] = this.edgeHalfWidth[ k ];
			heap.push( g[ k ], k );

		}

		while ( heap.size > 0 ) {

			const d = heap.topKey;
			const i = heap.pop();
			if ( done[ i ] ) continue;
			done[ i ] = 1;
			order.push( i );
			const src = this.edgeSource[ i ];
			const x = this.edgeEntry[ i ];
			for ( const e of this.transitionsInto[ src ] ) {

				if ( this.arrives( e, b ) || done[ e ] ) continue;
				const v = this.edgeSpan[ e ] + this.wait( src, this.edgeLand[ e ], x ) + d;
				// every wait is at least one step, so all of e's minimisers are popped before e
				if ( v < g[ e ] || ( v === g[ e ] && i < next[ e ] ) ) {

					if ( v < g[ e ] ) heap.push( v, e );
					g[ e ] = v;
					next[ e ] = i;

				}

			}

		}

		const loop = new Float64Array( T ).fill( INF );
		for ( const i of order ) { // a transition's next one was popped before it

			loop[ i ] = this.arrives( i, b ) ? this.goal( i ) : g[ i ] - g[ next[ i ] ] + loop[ next[ i ] ];

		}

		this.stepsToReach.push( g );
		this.nextOnRoute.push( next );
		this.stepsToLoop.push( loop );

	}

	/** True when every transition of the route to b that starts with u can be played (its blocks are in). */
	routeAvailable( b, u, available ) {

		const next = this.nextOnRoute[ b ];
		for ( let e = u, hops = 0; e >= 0 && hops <= this.transitionCount; e = next[ e ], hops ++ ) {

			if ( ! available( e ) ) return false;
			if ( this.arrives( e, b ) ) return true;

		}

		return false;

	}

	/**
	 * The transition out of m (lowest index on ties) minimising r + wait + G_b for a request for b
	 * made standing at (m, f) r steps ahead; -1 when none. The sum is left in `bestTotal`.
	 * `available` (transition index -> bool, or null) skips transitions that cannot be played yet.
	 * Allocates nothing (the player calls it while playing).
	 */
	best( b, m, f, r, available = null ) {

		const g = this.stepsToReach[ b ];
		const out = this.transitionsOut[ m ];
		let best = - 1;
		let total = INF;
		for ( let i = 0; i < out.length; i ++ ) {

			const u = out[ i ];
			if ( ! ( g[ u ] < INF ) || ( available !== null && ! this.routeAvailable( b, u, available ) ) ) continue;
			const s = r + this.wait( m, f, this.edgeEntry[ u ] ) + g[ u ];
			if ( s < total ) {

				best = u;
				total = s;

			}

		}

		this.bestTotal = total;
		return best;

	}

	/** Transition indices of the route to b that starts with transition k. */
	route( b, k ) {

		const out = [ k ];
		const next = this.nextOnRoute[ b ];
		while ( ! this.arrives( out[ out.length - 1 ], b ) ) {

			const nxt = next[ out[ out.length - 1 ] ];
			if ( nxt < 0 || out.length > this.transitionCount ) throw new Error( `route to motion ${ b } broken after transition ${ out[ out.length - 1 ] }` );
			out.push( nxt );

		}

		return out;

	}

	/**
	 * The plan of a request for motion b made standing at (m, f) r steps ahead; null when b
	 * cannot be reached from there, else { transition, wait, firstWait, frameWait, route }: the
	 * first transition, steps until b's loop (its first frame without a loop) along the route,
	 * until that transition's first frame, until b's first frame (what the plan minimises), and
	 * the transition indices of the route.
	 */
	plan( b, m, f, r = 0, available = null ) {

		const u = this.best( b, m, f, r, available );
		if ( u < 0 ) return null;
		const total = this.bestTotal;
		return {
			transition: u,
			wait: total - this.stepsToReach[ b ][ u ] + this.stepsToLoop[ b ][ u ],
			firstWait: r + this.wait( m, f, this.edgeEntry[ u ] ),
			frameWait: total,
			route: this.route( b, u ),
		};

	}

	/** [frame, r] of every tap moment of motion a's idle playing (one pass of its loop, or lo..hi). */
	taps( a ) {

		const out = [];
		if ( ! this.hasLoop[ a ] ) {

			for ( let f = this.lo[ a ]; f <= this.hi[ a ]; f ++ ) out.push( [ f, 0 ] );
			return out;

		}

		const L = this.transitionCount + a;
		const n = this.edgeHalfWidth[ L ];
		for ( let f = this.edgeTo[ L ] + n; f <= this.edgeFrom[ L ] - n; f ++ ) out.push( [ f, 0 ] );
		for ( let k = 0; k < 2 * n; k ++ ) out.push( [ this.edgeLand[ L ], this.edgeSpan[ L ] - k ] );
		return out;

	}

	/**
	 * For every tap moment of a (`taps(a)`): steps until b's loop (`wait`), until b's first frame
	 * (`frameWait`), Infinity where b cannot be reached, and the first transition (`first`, -1).
	 */
	tapWaits( a, b ) {

		const taps = this.taps( a );
		const wait = new Float64Array( taps.length ).fill( INF );
		const frameWait = new Float64Array( taps.length ).fill( INF );
		const first = new Int32Array( taps.length ).fill( - 1 );
		taps.forEach( ( [ f, r ], i ) => {

			const u = this.best( b, a, f, r );
			if ( u < 0 ) return;
			wait[ i ] = this.bestTotal - this.stepsToReach[ b ][ u ] + this.stepsToLoop[ b ][ u ];
			frameWait[ i ] = this.bestTotal;
			first[ i ] = u;

		} );
		return { wait, frameWait, first };

	}

	/** reach[a][b]: some tap moment of a can reach b (the diagonal is true). */
	reach() {

		const M = this.motionCount;
		const R = Array.from( { length: M }, ( _, a ) => Array.from( { length: M }, ( _2, b ) => a === b ) );
		for ( let a = 0; a < M; a ++ ) {

			const taps = this.taps( a );
			for ( let b = 0; b < M && taps.length; b ++ ) {

				if ( a === b ) continue;
				const g = this.stepsToReach[ b ];
				R[ a ][ b ] = Array.prototype.some.call( this.transitionsOut[ a ], ( u ) => g[ u ] < INF && taps.some( ( [ f ] ) => this.wait( a, f, this.edgeEntry[ u ] ) < INF ) );

			}

		}

		return R;

	}

}

/**
 * The playback model of a viewer manifest: "kinegraph.viewer/2", a stored "kinegraph.viewer/1"
 * package, or the manifest-like graphs of tests/golden/playback_cases.json.
 *
 * /2: each edge's `n`, the loop's `alignment`, `start`. /1 (read as /2): an edge's n is its
 * splice's (0 without one), start is the loop start of the first motion with a loop, and
 * transitions whose entry (from_frame - n + 1) lies outside their source's loop (its whole
 * motion without one) are ignored: /1 packages store only loop and landing frames, and the /1
 * player never took them either.
 *
 * A motion's `range` [lo, hi], when given, must equal the one the rules give: the encoder
 * stored exactly the frames of its range and computed the announced waits with the same rules,
 * so a different range means a package made with other rules; it is refused (an Error naming the
 * motion) rather than played with frames missing and waits that do not hold.
 */
export function modelFromManifest( manifest ) {

	const legacy = manifest.format === FORMAT_1;
	const motions = manifest.motions;
	const index = new Map( motions.map( ( mo, i ) => [ mo.id, i ] ) );
	const motionOf = ( id, what ) => {

		const i = index.get( id );
		if ( i === undefined ) throw new Error( `${ what } names motion ${ id }, which is not in this package` );
		return i;

	};

	const splices = manifest.splices || [];
	const halfWidth = ( edge ) => {

		if ( ! legacy && edge.n !== undefined && edge.n !== null ) return edge.n;
		const s = edge.splice;
		return s !== null && s !== undefined && splices[ s ] ? splices[ s ].n : 0;

	};

	const matrixOf = ( al ) => ( al && al.matrix ? al.matrix : null );
	const loops = motions.map( ( mo ) => ( mo.loop ? { start: mo.loop.start, end: mo.loop.end, n: halfWidth( mo.loop ), matrix: legacy ? null : matrixOf( mo.loop.alignment ) } : null ) );
	const transitions = manifest.transitions.map( ( t, k ) => {

		const source = motionOf( t.from, `transition ${ k }` );
		const n = halfWidth( t );
		let ignored = false;
		if ( legacy ) {

			const mo = motions[ source ];
			const [ s, e ] = mo.loop ? [ mo.loop.start, mo.loop.end ] : mo.play ? [ mo.play.start, mo.play.end ] : [ 0, mo.frames - 1 ];
			const entry = t.from_frame - n + 1;
			ignored = entry < s || entry > e;

		}

		return { source, target: motionOf( t.to, `transition ${ k }` ), fromFrame: t.from_frame, toFrame: t.to_frame, n, matrix: matrixOf( t.alignment ), ignored };

	} );
	const start = ! legacy && manifest.start ? { motion: motionOf( manifest.start.motion, 'start' ), frame: manifest.start.frame } : null;
	const model = new PlaybackModel( { frames: motions.map( ( mo ) => mo.frames ), loops, transitions, start } );
	motions.forEach( ( mo, i ) => {

		if ( ! mo.range ) return;
		if ( mo.range[ 0 ] !== model.lo[ i ] || mo.range[ 1 ] !== model.hi[ i ] ) {

			throw new Error( `viewer package motion ${ mo.id } has range [${ mo.range }] but the playback rules give [${ model.lo[ i ] }, ${ model.hi[ i ] }]: it was made with other rules; publish it again` );

		}

	} );
	return model;

}

function columnMajor( rows ) {

	const m = new Float64Array( 16 );
	for ( let r = 0; r < 4; r ++ ) for ( let c = 0; c < 4; c ++ ) m[ c * 4 + r ] = rows[ r ][ c ];
	return m;

}

// one model per package
const models = new WeakMap();

/** The playback model of a ViewerPackage, made once per package (players of one package share it). */
export function playbackModelOf( pkg ) {

	let md = models.get( pkg );
	if ( ! md ) {

		md = modelFromManifest( pkg.manifest );
		models.set( pkg, md );

	}

	return md;


}

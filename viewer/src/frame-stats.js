// Per-frame timing figures of the viewer (milliseconds), kept in preallocated samples so that
// recording never allocates while the figure plays. Read through window.kinegraph.frameStats().

const CAPACITY = 1 << 15; // samples kept per figure (18 minutes at 30 fps); later ones only count

/** The samples of one per-frame figure. */
export class Samples {

	constructor() {

		this.total = 0;
		this.count = 0;
		this.max = 0;
		this.samples = new Float64Array( CAPACITY );

	}

	record( ms ) {

		if ( this.count < CAPACITY ) this.samples[ this.count ] = ms;
		this.total += ms;
		this.count ++;
		if ( ms > this.max ) this.max = ms;

	}

	/** { count, mean, p50, p95, p99, max, over } (over: samples above `limit` ms). */
	summary( limit ) {

		const n = Math.min( this.count, CAPACITY );
		const v = this.samples.slice( 0, n ).sort();
		const at = ( q ) => ( n ? v[ Math.min( n - 1, Math.ceil( q * n ) - 1 ) ] : 0 );
		let over = 0;
		for ( let i = 0; i < n; i ++ ) if ( v[ i ] > limit ) over ++;
		return { count: this.count, mean: this.count ? this.total / this.count : 0, p50: at( 0.5 ), p95: at( 0.95 ), p99: at( 0.99 ), max: this.max, over };

	}

}

/**
 * The viewer's figures: per drawn frame its script time (player step + draw calls) split into the
 * step (player step and CloudView.showFrame) and the render (renderer.render: three.js and the
 * WebGL calls, which can wait for the GPU process); per animation frame the gap since the previous
 * one (a hitch anywhere on the main thread shows here); per arrived block the viewer's handling.
 */
export class FrameStats {

	constructor() {

		this.reset();

	}

	reset() {

		this.script = new Samples();
		this.step = new Samples();
		this.render = new Samples();
		this.gap = new Samples();
		this.arrival = new Samples();

	}

	/** Percentiles: { script, step, render, gap, arrival } (over: above 4 ms, gaps above 1.5 periods at `fps`). */
	summary( fps ) {

		return {
			script: this.script.summary( 4 ),
			step: this.step.summary( 4 ),
			render: this.render.summary( 4 ),
			gap: this.gap.summary( 1500 / fps ),
			arrival: this.arrival.summary( 4 ),
		};

	}

}

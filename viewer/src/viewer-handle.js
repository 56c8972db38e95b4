// window.kinegraph: the viewer's read-only handle for tests and kiosks (its state, the player and
// the view, and a few hooks: ask for a motion as a tap does, read the canvas, per-frame figures).

import { figureOnScreen } from './follow.js';

// the canvas read back: { width, height, lit, box } (lit = pixels differing from the background #14161c)
function litPixels( view ) {

	const gl = view.renderer.getContext();
	const w = gl.drawingBufferWidth;
	const h = gl.drawingBufferHeight;
	const px = new Uint8Array( w * h * 4 );
	gl.readPixels( 0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px );
	let lit = 0;
	let minX = w, maxX = - 1, minY = h, maxY = - 1;
	for ( let y = 0; y < h; y ++ ) for ( let x = 0; x < w; x ++ ) {

		const k = ( y * w + x ) * 4;
		if ( Math.abs( px[ k ] - 0x14 ) + Math.abs( px[ k + 1 ] - 0x16 ) + Math.abs( px[ k + 2 ] - 0x1c ) > 24 ) {

			lit ++;
			if ( x < minX ) minX = x;
			if ( x > maxX ) maxX = x;
			if ( y < minY ) minY = y;
			if ( y > maxY ) maxY = y;

		}

	}

	return { width: w, height: h, lit, box: [ minX, minY, maxX, maxY ] };

}

/** The handle of a ViewerApp. */
export function viewerHandle( app ) {

	return {
		state: app.state,
		get player() { return app.player; },
		get view() { return app.view; },
		get controls() { return app.controls; },
		get follow() { return app.follow; },
		/** Ask for motion `id` as a tap does; returns the request's answer (state.lastRequest). */
		request( id ) {

			app.attract.touched(); // a script asking (tests, a kiosk's own controller) is in control as a touch is
			const i = app.pkg.motionIndex.get( id );
			if ( i === undefined ) throw new Error( `no motion ${ id }` );
			app.requestMotion( i );
			return app.state.lastRequest;

		},
		/** Render now and read the canvas back: { width, height, lit, box }. */
		readPixels() {

			app.drawFrame();
			return litPixels( app.view );

		},
		/** The shown figure's centre (world) and where it is on screen: { centre, ndc, camera }. */
		figureOnScreen: () => figureOnScreen( app.view, app.player ),
		resetStats: () => app.stats.reset(),
		/** Percentiles of the per-frame figures: { script, step, render, gap, arrival } (ms; over: samples above 4 ms, gaps above 1.5 periods). */
		frameStats: () => app.stats.summary( app.player ? app.player.fps : 30 ),
	};

}

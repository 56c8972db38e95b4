// Browser tests of the tablet viewer in real headless Chromium (touch tablet viewport).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { REPO } from './fixture.mjs';
import { startKinegraph } from './kinegraph-server.mjs';
import { launch, tabletContext } from './browser.mjs';
import { assertPageHeaders, watchCsp } from '../csp.mjs';
import { modelFromManifest } from '../../../viewer/src/player.js';

const ART = join( REPO, 'artifacts', 'viewer' );

let server;
let browser;
let TOKEN;
let REVOKED;

before( async () => {

	mkdirSync( ART, { recursive: true } );
	server = await startKinegraph(); // a real `kinegraph serve`: upload, build and publish via REST
	TOKEN = server.share.token;
	REVOKED = server.share.revoked_token;
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	if ( server ) await server.close();

} );

async function openShare( context, token = TOKEN ) {

	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	const response = await page.goto( `${ server.url }/v/${ token }` );
	return { page, errors, response };

}

const playing = ( page ) => page.waitForFunction( () => globalThis.kinegraph && globalThis.kinegraph.state.phase === 'playing', null, { timeout: 20000 } );

test( 'a share link shows the figure, and a tap switches motion within the announced wait', async () => {

	const context = await tabletContext( browser );
	const csp = await watchCsp( context ); // the viewer works under its Content-Security-Policy (issue 13)
	try {

		const { page, errors, response } = await openShare( context );
		await assertPageHeaders( response );
		await playing( page );
		await page.waitForFunction( () => globalThis.kinegraph.state.framesPlayed > 5 && globalThis.kinegraph.state.loadedMs !== null, null, { timeout: 20000 } );
		const px = await page.evaluate( () => globalThis.kinegraph.readPixels() );
		// the figure: lit pixels in a tall box near the middle of the canvas
		assert.ok( px.lit > 0.003 * px.width * px.height, `only ${ px.lit } lit pixels` );
		const [ x0, y0, x1, y1 ] = px.box;
		assert.ok( y1 - y0 > 0.4 * px.height && ( x0 + x1 ) / 2 > px.width * 0.3 && ( x0 + x1 ) / 2 < px.width * 0.7, `figure box ${ px.box }` );
		await page.screenshot( { path: join( ART, 'tablet-landscape.png' ) } );
		assert.equal( await page.locator( '#motions button' ).count(), server.share.motions.length );
		assert.equal( await page.locator( '#title' ).textContent(), 'Exercise corner' );
		assert.equal( await page.locator( '#motions button' ).first().textContent(), server.share.motions[ 0 ].name );

		// record every step the player shows from here on, and the plan the tap makes
		await page.evaluate( () => {

			const p = globalThis.kinegraph.player;
			const rec = globalThis.__rec = { steps: [], request: null };
			const step = p.step.bind( p );
			const request = p.request.bind( p );
			p.step = () => {

				step();
				rec.steps.push( [ p.frameCount, p.motion, p.frame, p.currentEdge, p.spliceFrame ] );
				return p;

			};
			p.request = ( id ) => {

				const r = request( id );
				if ( ! rec.request ) rec.request = { at: p.frameCount, ...r };
				return r;

			};

		} );
		// tap a motion reachable from here: the button shows the pending switch, which happens after the announced wait
		const target = page.locator( '#motions button:not(.current):not([disabled])' ).first();
		const id = await target.getAttribute( 'data-motion' );
		// whether the tapped button is marked pending, seen as it happens (by the time a locator asks,
		// a switch a few frames away may be over on a busy machine)
		await page.evaluate( ( m ) => {

			const rec = globalThis.__rec;
			rec.pendingSeen = false;
			new MutationObserver( () => {

				if ( document.querySelector( `#motions button.pending[data-motion="${ m }"]` ) ) rec.pendingSeen = true;

			} ).observe( document.getElementById( 'motions' ), { subtree: true, attributes: true, attributeFilter: [ 'class' ] } );

		}, id );
		await target.tap();
		const req = await page.evaluate( () => globalThis.kinegraph.state.lastRequest );
		assert.ok( req.ok && req.motion === id && req.waitFrames >= 1 && req.frameWaitFrames >= 1, JSON.stringify( req ) );
		await page.waitForFunction( () => globalThis.__rec.pendingSeen, null, { timeout: 20000 } );
		await page.waitForFunction( ( m ) => globalThis.kinegraph.state.lastArrival && globalThis.kinegraph.state.lastArrival.motion === m, id, { timeout: 20000 } );
		const arr = await page.evaluate( () => globalThis.kinegraph.state.lastArrival );
		// the announced waits are what the tablet played: the target's first frame frameWaitFrames
		// steps after the tap, its loop waitFrames steps after it (the playback model of the manifest)
		await page.waitForFunction( ( w ) => globalThis.__rec.steps.length && globalThis.__rec.steps[ globalThis.__rec.steps.length - 1 ][ 0 ] - globalThis.__rec.request.at >= w, req.waitFrames, { timeout: 20000 } );
		const rec = await page.evaluate( () => globalThis.__rec );
		const md = modelFromManifest( await page.evaluate( () => globalThis.kinegraph.player.manifest ) );
		const b = await page.evaluate( ( m ) => globalThis.kinegraph.player.motionIdx( m ), id );
		const L = md.loopEdge( b );
		let frameAt = - 1, loopAt = - 1;
		for ( const [ count, motion, frame, edge, k ] of rec.steps ) {

			const f = frame >= 0 ? frame : ( k >= md.edgeHalfWidth[ edge ] ? md.edgeTo[ edge ] + k - md.edgeHalfWidth[ edge ] : - 1 );
			if ( count <= rec.request.at || motion !== b || f < 0 ) continue;
			if ( frameAt < 0 ) frameAt = count - rec.request.at;
			if ( loopAt < 0 && ( L < 0 || ( f >= md.edgeTo[ L ] && f <= md.edgeFrom[ L ] ) ) ) loopAt = count - rec.request.at;

		}

		assert.equal( rec.request.waitFrames, req.waitFrames );
		assert.deepEqual( [ frameAt, loopAt ], [ rec.request.frameWaitFrames, rec.request.waitFrames ] );
		// fulfilled at the end of the route's last transition (its span after its first frame),
		// while that step is being played (the page counts it once it is done)
		const last = rec.request.transitions[ rec.request.transitions.length - 1 ];
		assert.equal( arr.framesPlayed - req.framesPlayed, rec.request.frameWaitFrames - md.edgeHalfWidth[ last ] + md.edgeSpan[ last ] - 1 );
		assert.equal( await page.locator( '#motions button.current' ).getAttribute( 'data-motion' ), id );
		await page.screenshot( { path: join( ART, 'tablet-after-switch.png' ) } );
		assert.deepEqual( errors, [] );
		assert.deepEqual( csp, [], 'no CSP violation in the viewer (WebGL, decode worker, service worker)' );

	} finally {

		await context.close();

	}

} );

test( 'blocks stay as downloaded and the shown frame is decoded into the streaming buffers, and playing makes or resizes no GPU buffer and compiles no shader', async () => {

	const context = await tabletContext( browser );
	try {

		const { page, errors } = await openShare( context );
		await playing( page );
		await page.waitForFunction( () => globalThis.kinegraph.state.loadedMs !== null, null, { timeout: 20000 } );
		const shown = await page.evaluate( async () => {

			const { decodeFrame } = await import( new URL( 'src/codec.js', location.href ).href ); // the page is /v/{token}
			const k = globalThis.kinegraph;
			const pkg = k.player.pkg;
			const v = k.view;
			// what the package holds: the blocks' bytes and colour-run indices, nothing decoded
			const held = pkg.blocks.reduce( ( s, b, i ) => s + ( b ? pkg.memoryOf( i ) : 0 ), 0 );
			const bytes = pkg.blocks.reduce( ( s, b ) => s + ( b ? b.bytes.byteLength : 0 ), 0 );
			await new Promise( ( r ) => requestAnimationFrame( r ) );
			const b = pkg.blocks[ v.shownBlock ];
			const n = b.offsets[ v.shownLocal + 1 ] - b.offsets[ v.shownLocal ];
			const q = new v.positionArray.constructor( 3 * n );
			const c = new Uint8Array( 3 * n );
			decodeFrame( b, v.shownLocal, q, b.hasColors ? c : null );
			const same = q.every( ( x, i ) => x === v.positionArray[ i ] ) && ( ! b.hasColors || c.every( ( x, i ) => x === v.colorArray[ i ] ) );
			return { same, n, drawn: v.points.geometry.drawRange.count, held, resident: pkg.residentBytes, bytes };

		} );
		assert.ok( shown.same && shown.n > 0 && shown.drawn === shown.n, JSON.stringify( shown ) );
		assert.equal( shown.resident, shown.held );
		assert.ok( shown.resident < 1.01 * shown.bytes, `the package holds ${ shown.resident } bytes for ${ shown.bytes } downloaded` );

		// count GL buffer creations and uploads over 2.5 s of playing, with a switch (splices) and
		// several block changes: only the shown frame's range may be uploaded
		const gl = await page.evaluate( async () => {

			const k = globalThis.kinegraph;
			const ctx = k.view.renderer.getContext();
			const n = { createBuffer: 0, bufferData: 0, subBytesMax: 0, frames: 0, blocks: new Set() };
			const orig = { createBuffer: ctx.createBuffer, bufferData: ctx.bufferData, bufferSubData: ctx.bufferSubData };
			ctx.createBuffer = function ( ...a ) { n.createBuffer ++; return orig.createBuffer.apply( this, a ); };
			ctx.bufferData = function ( ...a ) { n.bufferData ++; return orig.bufferData.apply( this, a ); };
			ctx.bufferSubData = function ( target, offset, data, srcOffset = 0, length = 0 ) {

				const bytes = ( length || ( data.length - srcOffset ) ) * ( data.BYTES_PER_ELEMENT || 1 );
				if ( bytes > n.subBytesMax ) n.subBytesMax = bytes;
				return orig.bufferSubData.apply( this, arguments );

			};
			const ids = k.player.manifest.motions.map( ( m ) => m.id );
			k.request( ids[ ( k.player.motion + 1 ) % ids.length ] );
			const programs = k.view.renderer.info.programs.length;
			document.getElementById( 'skeleton' ).click(); // the overlay's first showing compiles nothing
			setTimeout( () => document.getElementById( 'skeleton' ).click(), 1200 );
			const t0 = performance.now();
			await new Promise( ( done ) => {

				const watch = () => {

					n.frames ++;
					n.blocks.add( k.player.cloudRef.block );
					if ( performance.now() - t0 < 2500 ) requestAnimationFrame( watch );
					else done();

				};
				requestAnimationFrame( watch );

			} );
			Object.assign( ctx, orig );
			n.newPrograms = k.view.renderer.info.programs.length - programs;
			return { ...n, blocks: n.blocks.size, frameBytes: k.player.pkg.maxPointsPerFrame * 3, creations: k.view.bufferCreations };

		} );
		assert.ok( gl.blocks >= 2, `the figure stayed in one block: ${ JSON.stringify( gl ) }` );
		assert.equal( gl.createBuffer, 0, JSON.stringify( gl ) );
		assert.equal( gl.bufferData, 0, JSON.stringify( gl ) );
		assert.ok( gl.subBytesMax > 0 && gl.subBytesMax <= gl.frameBytes, JSON.stringify( gl ) );
		assert.ok( gl.creations <= 3, JSON.stringify( gl ) );
		assert.equal( gl.newPrograms, 0, JSON.stringify( gl ) );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

test( 'portrait, Japanese, skeleton overlay and pause', async () => {

	const context = await tabletContext( browser, { portrait: true, locale: 'ja-JP' } );
	try {

		const { page, errors } = await openShare( context );
		await playing( page );
		assert.equal( await page.locator( '#pause' ).textContent(), '一時停止' );
		await page.locator( '#skeleton' ).tap();
		await page.locator( '#pause' ).tap();
		const f0 = await page.evaluate( () => globalThis.kinegraph.state.framesPlayed );
		await page.waitForTimeout( 300 );
		assert.equal( await page.evaluate( () => globalThis.kinegraph.state.framesPlayed ), f0 );
		assert.equal( await page.locator( '#pause' ).textContent(), '再生' );
		const px = await page.evaluate( () => globalThis.kinegraph.readPixels() );
		assert.ok( px.lit > 0.002 * px.width * px.height );
		await page.screenshot( { path: join( ART, 'tablet-portrait-ja.png' ) } );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

/** Touch points through CDP (Playwright's tap is one finger only). */
async function touch( cdp, type, points ) {

	await cdp.send( 'Input.dispatchTouchEvent', { type, touchPoints: points.map( ( [ x, y ], id ) => ( { x, y, id } ) ) } );

}

test( 'one finger orbits, two fingers pinch-zoom, reset view puts the figure back', async () => {

	const context = await tabletContext( browser );
	try {

		const { page } = await openShare( context );
		await playing( page );
		const cdp = await context.newCDPSession( page );
		const view = () => page.evaluate( () => {

			const { camera } = globalThis.kinegraph.view;
			const t = globalThis.kinegraph.controls.target;
			const d = camera.position.distanceTo( t );
			return { d, azimuth: Math.atan2( camera.position.x - t.x, camera.position.z - t.z ) };

		} );
		const v0 = await view();
		await touch( cdp, 'touchStart', [ [ 400, 400 ] ] );
		for ( let k = 1; k <= 8; k ++ ) await touch( cdp, 'touchMove', [ [ 400 + 25 * k, 400 ] ] );
		await touch( cdp, 'touchEnd', [] );
		const v1 = await view();
		assert.ok( Math.abs( v1.azimuth - v0.azimuth ) > 0.3, `azimuth ${ v0.azimuth } -> ${ v1.azimuth }` );
		assert.ok( Math.abs( v1.d - v0.d ) < 1e-6 );
		await touch( cdp, 'touchStart', [ [ 450, 400 ], [ 550, 400 ] ] );
		for ( let k = 1; k <= 8; k ++ ) await touch( cdp, 'touchMove', [ [ 450 - 20 * k, 400 ], [ 550 + 20 * k, 400 ] ] );
		await touch( cdp, 'touchEnd', [] );
		const v2 = await view();
		assert.ok( v2.d < 0.8 * v1.d, `pinch out: distance ${ v1.d } -> ${ v2.d }` );
		await page.locator( '#reset' ).tap();
		const v3 = await view();
		assert.ok( Math.abs( v3.d - v0.d ) < 0.05 && Math.abs( v3.azimuth - v0.azimuth ) < 0.05 );

	} finally {

		await context.close();

	}

} );

test( 'on a desktop the mouse orbits and the wheel zooms', async () => {

	const context = await browser.newContext( { viewport: { width: 1280, height: 800 } } );
	try {

		const { page, errors } = await openShare( context );
		await playing( page );
		const view = () => page.evaluate( () => {

			const { camera } = globalThis.kinegraph.view;
			const t = globalThis.kinegraph.controls.target;
			return { d: camera.position.distanceTo( t ), azimuth: Math.atan2( camera.position.x - t.x, camera.position.z - t.z ) };

		} );
		const v0 = await view();
		await page.mouse.move( 640, 400 );
		await page.mouse.down();
		await page.mouse.move( 840, 400, { steps: 8 } );
		await page.mouse.up();
		const v1 = await view();
		assert.ok( Math.abs( v1.azimuth - v0.azimuth ) > 0.3 );
		await page.mouse.wheel( 0, - 400 );
		await page.waitForTimeout( 100 );
		assert.ok( ( await view() ).d < v1.d );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

test( 'after one visit the animation plays again with the network cut (service worker)', async () => {

	const context = await tabletContext( browser );
	const csp = await watchCsp( context );
	try {

		const { page } = await openShare( context );
		await playing( page );
		await page.waitForFunction( () => globalThis.kinegraph.state.loadedMs !== null, null, { timeout: 20000 } );
		await page.evaluate( () => navigator.serviceWorker.ready );
		// the service worker holds all that this visit loaded (what came before it controlled the page, handed over)
		await page.waitForFunction( () => globalThis.kinegraph.state.offlineReady === true, null, { timeout: 20000 } );
		await context.setOffline( true );
		// the page says it is offline and keeps playing what it has
		await page.waitForFunction( () => ! document.getElementById( 'banner' ).hidden );
		assert.match( await page.locator( '#banner' ).textContent(), /Offline/ );
		await page.reload();
		await playing( page );
		await page.waitForFunction( () => globalThis.kinegraph.state.framesPlayed > 10 );
		const px = await page.evaluate( () => globalThis.kinegraph.readPixels() );
		assert.ok( px.lit > 0.003 * px.width * px.height );
		await page.screenshot( { path: join( ART, 'tablet-offline.png' ) } );
		assert.deepEqual( csp, [], 'no CSP violation, online or served by the service worker' );

	} finally {

		await context.setOffline( false );
		await context.close();

	}

} );

test( 'a network lost while loading: what has arrived plays on, the rest loads when it is back', async () => {

	// the network goes down after the first motion's blocks (the viewer plays once they are in)
	const info = await ( await fetch( `${ server.url }/api/v1/public/${ TOKEN }` ) ).json();
	const manifest = await ( await fetch( server.url + info.manifest_url ) ).json();
	const first = new Set( manifest.blocks.filter( ( b ) => b.holds.kind === 'motion' && b.holds.motion === manifest.motions[ 0 ].id ).map( ( b ) => b.file ) );
	assert.ok( first.size > 0 && first.size < manifest.blocks.length );
	const context = await tabletContext( browser );
	await context.route( '**/package/*.bin*', ( route ) => {

		const name = route.request().url().split( '/' ).pop().split( '?' )[ 0 ];
		return cut && ! first.has( name ) ? route.abort( 'internetdisconnected' ) : route.continue();

	} );
	let cut = true;
	try {

		const { page, errors } = await openShare( context );
		await playing( page );
		await page.waitForFunction( () => globalThis.kinegraph.state.waitingForNetwork, null, { timeout: 20000 } );
		assert.match( await page.locator( '#banner' ).textContent(), /network connection was lost/ );
		const f0 = await page.evaluate( () => globalThis.kinegraph.state.framesPlayed );
		await page.waitForTimeout( 300 );
		assert.ok( ( await page.evaluate( () => globalThis.kinegraph.state.framesPlayed ) ) > f0, 'playing goes on' );
		cut = false;
		await page.waitForFunction( () => globalThis.kinegraph.state.loadedMs !== null, null, { timeout: 20000 } );
		assert.equal( await page.evaluate( () => globalThis.kinegraph.state.blocksLoaded ), await page.evaluate( () => globalThis.kinegraph.state.blocks ) );
		assert.ok( await page.locator( '#banner' ).isHidden() );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();

	}

} );

test( 'a revoked link and an unknown link say so', async () => {

	const context = await tabletContext( browser );
	try {

		let { page } = await openShare( context, REVOKED );
		await page.waitForFunction( () => globalThis.kinegraph && globalThis.kinegraph.state.phase === 'error' );
		assert.equal( await page.evaluate( () => globalThis.kinegraph.state.error ), 'revoked' );
		assert.match( await page.locator( '#message-text' ).textContent(), /revoked/ );
		await page.screenshot( { path: join( ART, 'revoked.png' ) } );
		( { page } = await openShare( context, 'tok_none_0123456789abcdefghijkl' ) );
		await page.waitForFunction( () => globalThis.kinegraph && globalThis.kinegraph.state.phase === 'error' );
		assert.equal( await page.evaluate( () => globalThis.kinegraph.state.error ), 'not-found' );
		assert.match( await page.locator( '#message-text' ).textContent(), /unknown/ );

	} finally {

		await context.close();

	}

} );

test( 'a long motion name is shown whole in its button, in landscape and portrait', async () => {

	for ( const portrait of [ false, true ] ) {

		const context = await tabletContext( browser, { portrait } );
		try {

			const { page, errors } = await openShare( context );
			await playing( page );
			// eleven motions named as the Kinder-Gator takes are ("Put your hands on your hips and lean to the side"):
			// more buttons than the landscape column has room for
			const cut = await page.evaluate( () => {

				const box = document.querySelector( '#motions' );
				while ( box.children.length < 11 ) box.appendChild( box.children[ 0 ].cloneNode( true ) );
				for ( const b of box.querySelectorAll( 'button' ) ) b.textContent = 'Put your hands on your hips and lean to the side';
				return [ ...document.querySelectorAll( '#motions button' ) ].filter( ( b ) => b.scrollHeight > b.clientHeight + 1 ).length;

			} );
			assert.equal( cut, 0, `${ cut } buttons cut their name (portrait: ${ portrait })` );
			assert.deepEqual( errors, [] );

		} finally {

			await context.close();

		}

	}

} );

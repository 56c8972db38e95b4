// The tablet viewer: opens /v/{share_token}, streams the viewer package, plays the motion graph.
//
// window.kinegraph exposes the viewer's state for tests and kiosks (read-only use).

import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { loadPackage, GraphPlayer, decodeBlock, blockOrder } from './player.js';
import { CloudView } from './cloud-view.js';
import { FigureFollow, figureOnScreen } from './follow.js';
import { MESSAGES, pickLanguage } from './i18n.js';
import { QrScanner, viewerUrlOf } from './qr.js';

const DATA_CACHE = 'kinegraph-data-v1';
const lang = pickLanguage( navigator.languages && navigator.languages.length ? navigator.languages : [ navigator.language ] );
const t = MESSAGES[ lang ];
document.documentElement.lang = lang;

const $ = ( id ) => document.getElementById( id );
const token = decodeURIComponent( location.pathname.replace( /\/+$/, '' ).split( '/' ).pop() || '' );
const apiUrl = `/api/v1/public/${ encodeURIComponent( token ) }`;

const state = {
	token,
	lang,
	phase: 'loading', // loading | playing | error
	error: null, // 'not-found' | 'revoked' | 'offline' | 'failed' | 'webgl'
	offline: false,
	fromCache: false,
	name: '',
	firstFrameMs: null, // ms from navigation start to the first drawn frame
	playingMs: null, // ms from navigation start to playback start (first loop complete)
	loadedMs: null,
	blocksLoaded: 0,
	blocks: 0,
	bytes: 0,
	motion: null,
	frame: -1,
	splice: -1,
	pending: null,
	lastRequest: null,
	lastArrival: null,
	framesPlayed: 0,
	paused: false,
	waitingForNetwork: false,
	decoder: 'main', // where blocks are decoded: 'worker' | 'main'
	scriptMs: null, // per drawn frame: script time (player step + draw calls), see frameStats()
	gapMs: null, // per animation frame: time since the previous one (a hitch anywhere on the main thread shows here)
	stepMs: null, // its part in the player's step and CloudView.showFrame (choosing and copying the frame)
	renderMs: null, // its part in renderer.render (three.js and the WebGL calls, which can wait for the GPU process)
	arrivalMs: null, // per arrived block: time in the viewer's block handling (GPU-side setup)
	wakeLock: 'off', // Screen Wake Lock while playing: 'held' | 'off' | 'unsupported' | 'refused'
	attract: false, // the attract mode is touring the motions (nobody touched the screen for attractAfterS)
	attractAfterS: 0, // seconds without a touch before the tour starts (0: never); ?attract=SECONDS
	attractDwellS: 0, // seconds the tour shows each motion once it has arrived; ?attract_dwell=SECONDS
	attractRequests: 0, // motions the tour asked for so far
	budgetBytes: 0, // memory the package's blocks may hold (?budget_mb=, default 300 MB); blocks far from the figure are evicted
	residentBytes: 0, // memory the resident blocks hold now
	peakResidentBytes: 0,
	evictions: 0,
	waitingForBlocks: false, // a request waits for blocks still on their way (the status says "loading")
};
const STAT_CAPACITY = 1 << 15; // samples kept per figure (18 minutes at 30 fps); later ones only count

/** Preallocated samples of one per-frame figure (milliseconds), so recording never allocates. */
function newStats() {

	return { total: 0, count: 0, max: 0, samples: new Float64Array( STAT_CAPACITY ) };

}

function record( s, ms ) {

	if ( s.count < STAT_CAPACITY ) s.samples[ s.count ] = ms;
	s.total += ms;
	s.count ++;
	if ( ms > s.max ) s.max = ms;

}

/** { count, mean, p50, p95, p99, max, over } of recorded samples (over: samples above `limit` ms). */
function summarise( s, limit ) {

	const n = Math.min( s.count, STAT_CAPACITY );
	const v = s.samples.slice( 0, n ).sort();
	const at = ( q ) => ( n ? v[ Math.min( n - 1, Math.ceil( q * n ) - 1 ) ] : 0 );
	let over = 0;
	for ( let i = 0; i < n; i ++ ) if ( v[ i ] > limit ) over ++;
	return { count: s.count, mean: s.count ? s.total / s.count : 0, p50: at( 0.5 ), p95: at( 0.95 ), p99: at( 0.99 ), max: s.max, over };

}

state.scriptMs = newStats();
state.stepMs = newStats();
state.renderMs = newStats();
state.gapMs = newStats();
state.arrivalMs = newStats();

const api = { state, request: null, readPixels: null, resetStats: null, player: null, view: null, controls: null, follow: null, figureOnScreen: null };
globalThis.kinegraph = api;

// ---------------------------------------------------------------- messages
function showMessage( text, retry = false ) {

	$( 'message-text' ).textContent = text;
	$( 'message' ).hidden = false;
	$( 'retry' ).hidden = ! retry;

}

function fail( code, text, retry = false ) {

	state.phase = 'error';
	state.error = code;
	showMessage( text, retry );

}

function banner( text ) {

	$( 'banner' ).textContent = text || '';
	$( 'banner' ).hidden = ! text;

}

$( 'retry' ).textContent = t.retry;
$( 'retry' ).onclick = () => location.reload();
$( 'pause' ).textContent = t.pause;
$( 'reset' ).textContent = t.resetView;
$( 'skeleton' ).textContent = t.skeleton;
$( 'scan' ).textContent = t.scan;
$( 'scanner-close' ).textContent = t.close;
$( 'hint' ).textContent = t.hint;
$( 'status' ).textContent = t.loading;
$( 'attract' ).textContent = t.attract;

// kiosk settings from the link (?attract=90&attract_dwell=8): seconds without a touch before the
// attract tour starts (0 = never), seconds it shows each motion
function seconds( name, fallback, max ) {

	const v = Number( new URLSearchParams( location.search ).get( name ) );
	return new URLSearchParams( location.search ).has( name ) && Number.isFinite( v ) && v >= 0 ? Math.min( v, max ) : fallback;

}

state.attractAfterS = seconds( 'attract', 60, 86400 );
state.attractDwellS = seconds( 'attract_dwell', 8, 3600 );
state.budgetBytes = seconds( 'budget_mb', 300, 1e6 ) * 1e6;

// ---------------------------------------------------------------- offline support
// registered once the first loop plays, so its install does not compete with the first frames
function registerServiceWorker() {

	if ( 'serviceWorker' in navigator ) navigator.serviceWorker.register( 'sw.js', { scope: './' } ).catch( () => {} );

}

async function cachePut( url, response ) {

	try {

		const c = await caches.open( DATA_CACHE );
		await c.put( url, response );

	} catch { /* private mode or quota: playing still works, only offline replay does not */ }

}

async function cacheGet( url ) {

	try {

		const c = await caches.open( DATA_CACHE );
		return ( await c.match( url ) ) || null;

	} catch {

		return null;

	}

}

async function forgetToken() {

	try {

		const c = await caches.open( DATA_CACHE );
		for ( const req of await c.keys() ) {

			if ( req.url.includes( `/public/${ encodeURIComponent( token ) }` ) || req.url.endsWith( `/v/${ token }` ) ) await c.delete( req );

		}

	} catch { /* nothing cached */ }

}

/** fetch that keeps a copy for offline replay, and falls back to that copy without network. */
async function keptFetch( url ) {

	try {

		const res = await fetch( url, { cache: 'no-cache' } );
		if ( res.ok ) await cachePut( url, res.clone() );
		return res;

	} catch ( err ) {

		const copy = await cacheGet( url );
		if ( copy ) {

			state.fromCache = true;
			return copy;

		}

		err.offline = true;
		throw err;

	}

}

window.addEventListener( 'offline', () => {

	state.offline = true;
	if ( state.phase !== 'error' ) banner( state.blocksLoaded === state.blocks && state.blocks ? t.offlineCopy : t.networkLost );

} );
window.addEventListener( 'online', () => {

	state.offline = false;
	banner( '' );

} );

// ---------------------------------------------------------------- start
async function start() {

	if ( ! token || token === 'index.html' ) return fail( 'not-found', t.notFound );
	let info;
	try {

		const res = await keptFetch( apiUrl );
		if ( res.status === 404 ) {

			await forgetToken();
			return fail( 'not-found', t.notFound );

		}

		if ( res.status === 410 ) {

			await forgetToken();
			return fail( 'revoked', t.revoked );

		}

		if ( ! res.ok ) return fail( 'failed', t.failed( `HTTP ${ res.status }` ), true );
		info = await res.json();

	} catch ( err ) {

		return err.offline ? fail( 'offline', t.offlineNoCopy, true ) : fail( 'failed', t.failed( err.message ), true );

	}

	state.name = info.name || '';
	$( 'title' ).textContent = state.name;
	document.title = state.name ? `${ state.name } — kinegraph` : 'kinegraph';
	const version = encodeURIComponent( info.version_id || '' );
	const manifestUrl = info.manifest_url || info.manifest;
	try {

		await loadPackage( manifestUrl, {
			manifestUrl: `${ manifestUrl }?v=${ version }`,
			fetch: ( url ) => keptFetch( url.includes( '?' ) ? url : `${ url }?v=${ version }` ),
			onManifest: ( pkg ) => setup( pkg, info ),
			onBlock: ( i, pkg ) => blockArrived( i, pkg ),
			// blocks by need: the current motion, then the routes a tap can start, within the budget
			order: () => blockOrder( player ),
			budgetBytes: state.budgetBytes,
			onEvict: ( i ) => blockEvicted( i ),
			onError: () => banner( t.networkLost ),
			decode: workerDecoder(),
			// network lost while loading: say so, keep playing what is here, go on when it is back
			waitRetry: () => new Promise( ( resolve ) => {

				if ( state.phase === 'playing' ) banner( t.networkLost );
				else $( 'status' ).textContent = t.networkLost;
				state.waitingForNetwork = true;
				const done = () => {

					window.removeEventListener( 'online', done );
					clearTimeout( timer );
					state.waitingForNetwork = false;
					resolve();

				};
				const timer = setTimeout( done, 3000 );
				window.addEventListener( 'online', done );

			} ),
		} );
		banner( state.fromCache && ! navigator.onLine ? t.offlineCopy : '' );
		state.loadedMs = performance.now();

	} catch ( err ) {

		if ( state.phase === 'error' ) return;
		if ( state.phase === 'playing' ) {

			banner( t.networkLost );
			return;

		}

		if ( err.status === 410 ) return fail( 'revoked', t.revoked );
		if ( err.status === 404 ) return fail( 'not-found', t.notFound );
		return err.offline ? fail( 'offline', t.offlineNoCopy, true ) : fail( 'failed', t.failed( err.message ), true );

	}

}

// ---------------------------------------------------------------- block decoding
// blocks are decoded in a Web Worker so an arriving block does not hold up a frame; where
// module workers are unavailable, on the main thread (loadPackage without `decode`)
function workerDecoder() {

	let worker;
	try {

		worker = new Worker( new URL( './decode-worker.js', import.meta.url ), { type: 'module' } );

	} catch {

		return undefined;

	}

	const waiting = new Map();
	let nextId = 0;
	let sentManifest = false;
	let broken = false;
	const onMain = ( w ) => {

		try {

			w.resolve( { buffer: w.buffer, ...decodeBlock( w.manifest, w.index, w.buffer ) } );

		} catch ( err ) {

			w.reject( err );

		}

	};
	worker.onmessage = ( event ) => {

		const d = event.data;
		const w = waiting.get( d.id );
		waiting.delete( d.id );
		if ( d.error ) w.reject( new Error( d.error ) );
		else w.resolve( d );

	};
	// the worker could not start (or died): decode here, the page keeps working
	worker.onerror = () => {

		broken = true;
		state.decoder = 'main';
		for ( const w of waiting.values() ) onMain( w );
		waiting.clear();

	};
	state.decoder = 'worker';
	return ( index, buffer, p ) => new Promise( ( resolve, reject ) => {

		const w = { resolve, reject, index, buffer, manifest: p.manifest };
		if ( broken ) return onMain( w );
		const id = nextId ++;
		waiting.set( id, w );
		// a copy goes to the worker (well under a millisecond), so a failing worker loses nothing
		const copy = buffer.slice( 0 );
		worker.postMessage( { id, index, buffer: copy, manifest: sentManifest ? undefined : p.manifest }, [ copy ] );
		sentManifest = true;

	} );

}

// ---------------------------------------------------------------- playback
let pkg = null;
let player = null;
let view = null;
let controls = null;
let follow = null; // carries the camera along as the figure wanders (floor alignment)
let buttons = [];
let started = false;
let shownFirst = false;

function setup( p, info ) {

	pkg = p;
	state.blocks = pkg.manifest.blocks.length;
	try {

		view = new CloudView( pkg, $( 'view' ) );

	} catch ( err ) {

		fail( 'webgl', t.noWebGL );
		throw err;

	}

	player = new GraphPlayer( pkg, {
		isAvailable: ( ti ) => pkg.transitionReady( ti ),
		onEvent: ( e ) => {

			if ( e.type === 'arrive' ) {

				state.lastArrival = { motion: pkg.manifest.motions[ e.motion ].id, framesPlayed: state.framesPlayed };
				state.pending = null;

			}

			// every switch, a visitor's or the way home of a motion without a loop, moves "current":
			// the buttons are updated once the step is done (the player is mid-step here)
			buttonsStale = true;
			pkg.wake(); // what is needed next has changed

		},
	} );
	api.player = player;
	api.view = view;
	follow = new FigureFollow( player.pkg );
	api.follow = follow;
	controls = new OrbitControls( view.camera, $( 'view' ) );
	controls.enableDamping = false;
	controls.screenSpacePanning = true;
	controls.minDistance = 0.5;
	controls.maxDistance = 12;
	controls.addEventListener( 'change', () => ( dirty = true ) );
	api.controls = controls;
	const names = new Map( ( info.motions || [] ).map( ( m ) => [ m.id, m.name ] ) );
	const nav = $( 'motions' );
	nav.textContent = '';
	buttons = pkg.manifest.motions.map( ( mo, i ) => {

		const b = document.createElement( 'button' );
		b.type = 'button';
		b.textContent = names.get( mo.id ) || mo.name || mo.id;
		b.dataset.motion = mo.id;
		b.addEventListener( 'click', () => requestMotion( i ) );
		nav.appendChild( b );
		return b;

	} );
	resize();
	updateButtons();

}

function blockArrived( i, p ) {

	const t0 = performance.now();
	handleBlock( i, p );
	record( state.arrivalMs, performance.now() - t0 );

}

function blockEvicted( i ) {

	view.dropBlock( i );
	state.evictions ++;
	state.blocksLoaded = pkg.loadedCount;
	state.residentBytes = pkg.residentBytes;
	player.replan();
	buttonsStale = true;

}

function handleBlock( i, p ) {

	state.blocksLoaded = p.loadedCount;
	state.residentBytes = p.residentBytes;
	state.peakResidentBytes = Math.max( state.peakResidentBytes, p.residentBytes );
	state.bytes += p.manifest.blocks[ i ].bytes;
	view.addBlock( i );
	player.replan();
	const cloudBlock = player.cloudRef.block >= 0 ? player.cloudRef.block : player.jointRef.block;
	if ( ! shownFirst && p.hasBlock( cloudBlock ) && p.hasBlock( player.jointRef.block ) ) {

		shownFirst = true;
		placeCamera();
		drawFrame();
		state.firstFrameMs = performance.now();
		$( 'status' ).textContent = '';

	}

	if ( ! started && p.motionReady( 0 ) ) {

		started = true;
		state.phase = 'playing';
		state.playingMs = performance.now();
		last = performance.now();
		lastTouch = performance.now();
		requestAnimationFrame( tick );
		holdWakeLock();
		registerServiceWorker();
		// keep the page itself for an offline reload (the service worker serves it from the cache)
		fetch( location.href ).then( ( r ) => r.ok && cachePut( location.href, r ) ).catch( () => {} );

	}

	updateButtons();

}

function placeCamera() {

	follow.aim( view, player, controls.target ); // in front of the figure, the orbit target on it
	controls.update();
	controls.saveState();

}

function requestMotion( i ) {

	if ( ! player ) return;
	const r = player.request( i );
	pkg.wake(); // the blocks along the new route come first
	const name = buttons[ i ].textContent;
	// the request's answer, in player steps from state.framesPlayed at the tap: until the figure
	// shows the target's first frame (frameWaitFrames, what the status counts down), until its loop
	// (waitFrames), until the first transition starts (firstFrames); the route's motions (ids) and
	// transitions (indices). -1s when it cannot be reached (yet)
	state.lastRequest = { motion: pkg.manifest.motions[ i ].id, framesPlayed: state.framesPlayed, ok: r.ok, waitFrames: r.waitFrames, waitSeconds: r.waitSeconds, frameWaitFrames: r.frameWaitFrames, frameWaitSeconds: r.ok ? r.frameWaitFrames / player.fps : - 1, firstFrames: r.firstFrames, route: r.route.map( ( k ) => pkg.manifest.motions[ k ].id ), transitions: r.transitions };
	if ( ! player.canReach( i ) ) {

		$( 'status' ).textContent = t.unreachable( name );
		return;

	}

	state.pending = player.pending ? pkg.manifest.motions[ i ].id : null;
	pendingName = name;
	updateButtons();

}

let pendingName = '';

// Steps until the figure shows the first frame of the motion asked for, from the player's state
// (not the request's answer less the frames played since: a plan made again when blocks arrive may
// take a quicker route): the planned transition's countdown plus the steps from its first frame to
// the target's along the route (PlaybackModel.stepsToReach); inside a transition of the route,
// that figure less its frames shown. Right after a request it is frameWaitFrames. null: no plan yet.
function framesToTarget() {

	const md = player.model;
	const b = player.target;
	if ( b < 0 ) return null;
	if ( player.planned >= 0 ) return player.countdown + md.stepsToReach[ b ][ player.planned ];
	const e = player.currentEdge;
	if ( ! player.standing && e >= 0 && e < md.transitionCount && md.stepsToReach[ b ][ e ] < Infinity ) return Math.max( 0, md.stepsToReach[ b ][ e ] - player.spliceFrame );
	return null;

}

function updateButtons() {

	if ( ! player ) return;
	const here = player.heading;
	buttons.forEach( ( b, i ) => {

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

		const frames = framesToTarget();
		state.switchIn = frames === null ? null : { frames, framesPlayed: state.framesPlayed }; // what the status says, and when
		const s = frames === null ? null : frames / player.fps;
		// no plan yet: the route's blocks are on their way (a tap outran the network): say so
		state.waitingForBlocks = frames === null && player.planned < 0;
		$( 'status' ).textContent = state.waitingForBlocks ? `${ t.switchingNow( pendingName ) } ${ t.loadingMotion }`
			: s !== null && s > 0.05 ? t.switching( pendingName, s ) : t.switchingNow( pendingName );

	} else if ( state.phase === 'playing' ) {

		state.switchIn = null;
		$( 'status' ).textContent = '';

	}

}

let last = 0;
let acc = 0;
let buttonsStale = false; // a switch happened during the last steps: update the buttons once they are done
let dirty = true;
let statusTimer = 0;

function drawFrame() {

	view.showFrame( player.cloudRef, player.jointRef, player.world );
	view.render();

}

function tick( now ) {

	requestAnimationFrame( tick );
	attractCheck( performance.now() ); // the clock touches are timed with (rAF's timestamp may lag it)
	const dt = Math.min( 0.25, ( now - last ) / 1000 );
	if ( last > 0 ) record( state.gapMs, now - last );
	last = now;
	const t0 = performance.now();
	let stepped = false;
	if ( ! state.paused ) {

		acc += dt;
		const period = 1 / player.fps;
		let n = 0;
		while ( acc >= period && n < 4 ) {

			player.step();
			acc -= period;
			n ++;
			state.framesPlayed ++;
			stepped = true;

		}

		if ( n === 4 ) acc = 0; // a stalled tab does not fast-forward
		if ( stepped && state.framesPlayed % 15 === 0 ) pkg.wake(); // the current motion's blocks ahead of the figure come first

	}

	// the camera and its orbit target move along with the figure (the user's orbit and zoom kept)
	if ( follow.update( player.jointRef, player.world, dt, view.camera.position, controls.target ) ) dirty = true;

	if ( stepped || dirty ) {

		dirty = false;
		view.showFrame( player.cloudRef, player.jointRef, player.world );
		const t1 = performance.now();
		view.render();
		const t2 = performance.now();
		record( state.scriptMs, t2 - t0 );
		record( state.stepMs, t1 - t0 );
		record( state.renderMs, t2 - t1 );

	}

	if ( stepped ) {

		state.motion = pkg.manifest.motions[ player.motion ].id;
		state.frame = player.frame;
		state.splice = player.splice;
		if ( buttonsStale || ( player.pending && now - statusTimer > 200 ) ) {

			statusTimer = now;
			buttonsStale = false;
			updateButtons();

		}

	}

}

function resize() {

	if ( ! view ) return;
	const c = $( 'view' );
	view.resize( c.clientWidth, c.clientHeight );
	dirty = true;
	if ( ! started && shownFirst ) drawFrame();

}

window.addEventListener( 'resize', resize );
function setPaused( paused ) {

	state.paused = paused;
	$( 'pause' ).textContent = state.paused ? t.play : t.pause;
	if ( paused ) releaseWakeLock();
	else holdWakeLock();

}

$( 'pause' ).onclick = () => setPaused( ! state.paused );

// ---------------------------------------------------------------- kiosk: wake lock, attract mode
// The screen stays on while the figure plays (Screen Wake Lock); paused or hidden, it may dim.
// The browser drops the lock when the page is hidden; it is asked for again when it is shown.
let wakeLock = null;
let wakeAsking = false;

async function holdWakeLock() {

	if ( ! ( 'wakeLock' in navigator ) ) {

		state.wakeLock = 'unsupported';
		return;

	}

	if ( wakeLock || wakeAsking || state.paused || state.phase !== 'playing' || document.visibilityState !== 'visible' ) return;
	wakeAsking = true;
	try {

		const lock = await navigator.wakeLock.request( 'screen' );
		if ( state.paused || document.visibilityState !== 'visible' ) {

			lock.release().catch( () => {} );
			return;

		}

		wakeLock = lock;
		state.wakeLock = 'held';
		lock.addEventListener( 'release', () => {

			if ( wakeLock !== lock ) return;
			wakeLock = null;
			state.wakeLock = 'off';

		} );

	} catch {

		state.wakeLock = 'refused'; // no permission, low battery, or not allowed here: playing goes on

	} finally {

		wakeAsking = false;

	}

}

function releaseWakeLock() {

	if ( ! wakeLock ) return;
	const lock = wakeLock;
	wakeLock = null;
	state.wakeLock = 'off';
	lock.release().catch( () => {} );

}

document.addEventListener( 'visibilitychange', () => {

	if ( document.visibilityState === 'visible' ) holdWakeLock();

} );

// Attract mode: after attractAfterS without a touch, the figure tours the motions through the
// graph (each reachable motion in turn, shown attractDwellS once it has arrived); any touch, key
// or wheel hands control back at once (a tap on a button then asks for that motion as usual).
let lastTouch = performance.now();
let attractSettled = - 1; // when the tour's last request arrived (-1: on its way)

function touched() {

	lastTouch = performance.now();
	if ( state.attract ) {

		state.attract = false;
		$( 'attract' ).hidden = true;

	}

}

for ( const type of [ 'pointerdown', 'touchstart', 'keydown', 'wheel' ] ) window.addEventListener( type, touched, { capture: true, passive: true } );

function attractCheck( now ) {

	if ( ! state.attract ) {

		if ( state.attractAfterS <= 0 || state.phase !== 'playing' || now - lastTouch < state.attractAfterS * 1000 ) return;
		state.attract = true;
		$( 'attract' ).hidden = false;
		if ( state.paused ) setPaused( false );
		attractSettled = now - state.attractDwellS * 1000; // the first hop at once

	}

	if ( player.pending ) {

		attractSettled = - 1;
		return;

	}

	if ( attractSettled < 0 ) attractSettled = now;
	if ( now - attractSettled < state.attractDwellS * 1000 ) return;
	const n = buttons.length;
	const here = player.heading;
	for ( let k = 1; k < n; k ++ ) {

		const i = ( here + k ) % n;
		if ( ! player.canReach( i ) ) continue;
		requestMotion( i );
		state.attractRequests ++;
		attractSettled = - 1;
		return;

	}

	attractSettled = now; // nothing reachable yet (still loading): try again after a dwell

}
$( 'reset' ).onclick = () => {

	if ( controls ) placeCamera(); // in front of the figure where it is now
	dirty = true;

};
$( 'skeleton' ).onclick = () => {

	if ( ! view ) return;
	view.showSkeleton = ! view.showSkeleton;
	$( 'skeleton' ).setAttribute( 'aria-pressed', String( view.showSkeleton ) );
	dirty = true;

};

// ---------------------------------------------------------------- QR scanner
let scanner = null;
$( 'scan' ).onclick = async () => {

	$( 'scanner' ).hidden = false;
	$( 'scanner-text' ).textContent = t.scanHint;
	scanner = new QrScanner( $( 'scanner-video' ), ( text ) => {

		const url = viewerUrlOf( text, location.href );
		if ( url ) {

			scanner.stop();
			location.href = url;

		} else {

			$( 'scanner-text' ).textContent = t.scanNotOurs;

		}

	} );
	try {

		await scanner.start();

	} catch {

		$( 'scanner-text' ).textContent = t.scanNoCamera;

	}

};
$( 'scanner-close' ).onclick = () => {

	if ( scanner ) scanner.stop();
	$( 'scanner' ).hidden = true;

};

// ---------------------------------------------------------------- test hooks
api.request = ( id ) => {

	touched(); // a script asking (tests, a kiosk's own controller) is in control as a touch is
	const i = pkg.motionIndex.get( id );
	if ( i === undefined ) throw new Error( `no motion ${ id }` );
	requestMotion( i );
	return state.lastRequest;

};
/** Render now and read the canvas back: { width, height, lit } (lit = pixels differing from the background). */
api.readPixels = () => {

	drawFrame();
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

};
/** The shown figure's centre (world) and where it is on screen: { centre, ndc, camera }. */
api.figureOnScreen = () => figureOnScreen( view, player );
api.resetStats = () => {

	state.scriptMs = newStats();
	state.stepMs = newStats();
	state.renderMs = newStats();
	state.gapMs = newStats();
	state.arrivalMs = newStats();

};
/** Percentiles of the per-frame figures: { script, step, render, gap, arrival } (ms; over: samples above 4 ms, gaps above 1.5 periods). */
api.frameStats = () => ( {
	script: summarise( state.scriptMs, 4 ),
	step: summarise( state.stepMs, 4 ),
	render: summarise( state.renderMs, 4 ),
	gap: summarise( state.gapMs, 1500 / ( player ? player.fps : 30 ) ),
	arrival: summarise( state.arrivalMs, 4 ),
} );

start();

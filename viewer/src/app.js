// The tablet viewer: opens /v/{share_token}, streams the viewer package, plays the motion graph.
//
// One ViewerApp a page; window.kinegraph (viewer-handle.js) exposes its state for tests and kiosks.

import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { loadPackage } from './block-loader.js';
import { blockOrder } from './block-order.js';
import { GraphPlayer } from './graph-player.js';
import { CloudView } from './cloud-view.js';
import { FigureFollow } from './follow.js';
import { FrameStats } from './frame-stats.js';
import { MESSAGES, pickLanguage } from './i18n.js';
import { ScreenWakeLock, AttractTour } from './kiosk.js';
import { MotionButtons } from './motion-buttons.js';
import { SwitchForecast } from './switch-forecast.js';
import { OfflineCopy, networkBack } from './offline.js';
import { openScanner } from './scanner-panel.js';
import { viewerHandle } from './viewer-handle.js';

const $ = ( id ) => document.getElementById( id );

// kiosk settings from the link (?attract=90&attract_dwell=8&budget_mb=300): a number >= 0, at most `max`
function linkNumber( name, fallback, max ) {

	const q = new URLSearchParams( location.search );
	const v = Number( q.get( name ) );
	return q.has( name ) && Number.isFinite( v ) && v >= 0 ? Math.min( v, max ) : fallback;

}

class ViewerApp {

	constructor() {

		this.lang = pickLanguage( navigator.languages && navigator.languages.length ? navigator.languages : [ navigator.language ] );
		this.t = MESSAGES[ this.lang ];
		document.documentElement.lang = this.lang;
		this.token = decodeURIComponent( location.pathname.replace( /\/+$/, '' ).split( '/' ).pop() || '' );
		this.apiUrl = `/api/v1/public/${ encodeURIComponent( this.token ) }`;
		this.state = {
			token: this.token,
			lang: this.lang,
			phase: 'loading', // loading | playing | error
			error: null, // 'not-found' | 'revoked' | 'offline' | 'failed' | 'webgl'
			offline: false,
			fromCache: false, // the share came from the service worker's copy (no network)
			offlineReady: false, // the service worker holds everything this visit loaded (it plays again offline)
			name: '',
			firstFrameMs: null, // ms from navigation start to the first drawn frame
			playingMs: null, // ms from navigation start to playback start (first loop complete)
			loadedMs: null,
			blocksLoaded: 0,
			blocks: 0,
			bytes: 0,
			motion: null,
			frame: - 1,
			splice: - 1,
			pending: null,
			lastRequest: null,
			lastArrival: null,
			switchIn: null, // what the status counts down: { frames, framesPlayed } (null: no plan)
			framesPlayed: 0,
			paused: false,
			waitingForNetwork: false,
			wakeLock: 'off', // Screen Wake Lock while playing: 'held' | 'off' | 'unsupported' | 'refused'
			attract: false, // the attract mode is touring the motions (nobody touched the screen for attractAfterS)
			attractAfterS: linkNumber( 'attract', 60, 86400 ), // seconds without a touch before the tour starts (0: never)
			attractDwellS: linkNumber( 'attract_dwell', 8, 3600 ), // seconds the tour shows each motion once it has arrived
			attractRequests: 0, // motions the tour asked for so far
			budgetBytes: linkNumber( 'budget_mb', 300, 1e6 ) * 1e6, // memory the package's blocks may hold; blocks far from the figure are evicted
			residentBytes: 0, // memory the resident blocks hold now
			peakResidentBytes: 0,
			evictions: 0,
			waitingForBlocks: false, // a request waits for blocks still on their way (the status says "loading")
		};
		this.stats = new FrameStats();
		this.offline = new OfflineCopy();
		this.wakeLock = new ScreenWakeLock( this.state, () => ! this.state.paused && this.state.phase === 'playing' );
		this.attract = new AttractTour( this, $( 'attract' ) );
		this.pkg = null;
		this.player = null;
		this.view = null;
		this.controls = null;
		this.follow = null; // carries the camera along as the figure wanders (floor alignment)
		this.forecast = null; // the announcement of a tap that outran the network
		this.buttons = new MotionButtons( $( 'motions' ), $( 'status' ), this.t );
		this.started = false;
		this.shownFirst = false;
		this.last = 0; // the previous animation frame's time
		this.acc = 0; // seconds not stepped yet
		this.buttonsStale = false; // a switch happened during the last steps: update the buttons once they are done
		this.dirty = true;
		this.statusTimer = 0;
		this.scanner = null;
		this.tick = this.tick.bind( this );
		this.wireControls();

	}

	// ------------------------------------------------------------ messages
	showMessage( text, retry = false ) {

		$( 'message-text' ).textContent = text;
		$( 'message' ).hidden = false;
		$( 'retry' ).hidden = ! retry;

	}

	fail( code, text, retry = false ) {

		this.state.phase = 'error';
		this.state.error = code;
		this.showMessage( text, retry );

	}

	banner( text ) {

		$( 'banner' ).textContent = text || '';
		$( 'banner' ).hidden = ! text;

	}

	wireControls() {

		const t = this.t;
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
		$( 'pause' ).onclick = () => this.setPaused( ! this.state.paused );
		$( 'reset' ).onclick = () => {

			if ( this.controls ) this.placeCamera(); // in front of the figure where it is now
			this.dirty = true;

		};
		$( 'skeleton' ).onclick = () => {

			if ( ! this.view ) return;
			this.view.showSkeleton = ! this.view.showSkeleton;
			$( 'skeleton' ).setAttribute( 'aria-pressed', String( this.view.showSkeleton ) );
			this.dirty = true;

		};
		$( 'scan' ).onclick = () => ( this.scanner = openScanner( t ) );
		$( 'scanner-close' ).onclick = () => {

			if ( this.scanner ) this.scanner.stop();
			$( 'scanner' ).hidden = true;

		};
		window.addEventListener( 'resize', () => this.resize() );
		window.addEventListener( 'offline', () => {

			this.state.offline = true;
			if ( this.state.phase !== 'error' ) this.banner( this.state.blocksLoaded === this.state.blocks && this.state.blocks ? t.offlineCopy : t.networkLost );

		} );
		window.addEventListener( 'online', () => {

			this.state.offline = false;
			this.banner( '' );

		} );

	}

	// ------------------------------------------------------------ start
	async start() {

		const t = this.t;
		const state = this.state;
		if ( ! this.token || this.token === 'index.html' ) return this.fail( 'not-found', t.notFound );
		let info;
		try {

			// a 404 or 410 also makes the service worker forget its copy of this share
			const res = await this.offline.fetch( this.apiUrl );
			if ( res.status === 404 ) return this.fail( 'not-found', t.notFound );
			if ( res.status === 410 ) return this.fail( 'revoked', t.revoked );
			if ( ! res.ok ) return this.fail( 'failed', t.failed( `HTTP ${ res.status }` ), true );
			info = await res.json();

		} catch ( err ) {

			return err.offline ? this.fail( 'offline', t.offlineNoCopy, true ) : this.fail( 'failed', t.failed( err.message ), true );

		}

		state.name = info.name || '';
		$( 'title' ).textContent = state.name;
		document.title = state.name ? `${ state.name } — kinegraph` : 'kinegraph';
		const version = encodeURIComponent( info.version_id || '' );
		const manifestUrl = info.manifest_url || info.manifest;
		try {

			await loadPackage( manifestUrl, {
				manifestUrl: `${ manifestUrl }?v=${ version }`,
				fetch: ( url ) => this.offline.fetch( url.includes( '?' ) ? url : `${ url }?v=${ version }` ),
				onManifest: ( pkg ) => this.setup( pkg, info ),
				onBlock: ( i, pkg ) => this.blockArrived( i, pkg ),
				// blocks by need: the current motion, then the routes a tap can start, within the budget
				order: () => blockOrder( this.player, this.forecast.awaited ),
				budgetBytes: state.budgetBytes,
				onEvict: ( i ) => this.blockEvicted( i ),
				onError: () => this.banner( t.networkLost ),
				// network lost while loading: say so, keep playing what is here, go on when it is back
				waitRetry: () => {

					if ( state.phase === 'playing' ) this.banner( t.networkLost );
					else $( 'status' ).textContent = t.networkLost;
					state.waitingForNetwork = true;
					return networkBack().then( () => ( state.waitingForNetwork = false ) );

				},
			} );
			state.fromCache = this.offline.fromCache;
			this.banner( state.fromCache && ! navigator.onLine ? t.offlineCopy : '' );
			state.loadedMs = performance.now();

		} catch ( err ) {

			if ( state.phase === 'error' ) return;
			if ( state.phase === 'playing' ) {

				this.banner( t.networkLost );
				return;

			}

			if ( err.status === 410 ) return this.fail( 'revoked', t.revoked );
			if ( err.status === 404 ) return this.fail( 'not-found', t.notFound );
			return err.offline ? this.fail( 'offline', t.offlineNoCopy, true ) : this.fail( 'failed', t.failed( err.message ), true );

		}

		// what was loaded before the service worker controlled the page is handed to it
		state.offlineReady = await this.offline.keep().catch( () => false );

	}

	// ------------------------------------------------------------ playback
	setup( pkg, info ) {

		this.pkg = pkg;
		this.state.blocks = pkg.manifest.blocks.length;
		try {

			this.view = new CloudView( pkg, $( 'view' ) );

		} catch ( err ) {

			this.fail( 'webgl', this.t.noWebGL );
			throw err;

		}

		this.player = new GraphPlayer( pkg, {
			isAvailable: ( ti ) => pkg.transitionReady( ti ),
			onEvent: ( e ) => {

				if ( e.type === 'arrive' ) {

					this.state.lastArrival = { motion: pkg.manifest.motions[ e.motion ].id, framesPlayed: this.state.framesPlayed };
					this.state.pending = null;
					this.forecast.clear();

				}

				// every switch, a visitor's or the way home of a motion without a loop, moves "current":
				// the buttons are updated once the step is done (the player is mid-step here)
				this.buttonsStale = true;
				pkg.wake(); // what is needed next has changed

			},
		} );
		this.follow = new FigureFollow( pkg );
		this.forecast = new SwitchForecast( pkg );
		const controls = this.controls = new OrbitControls( this.view.camera, $( 'view' ) );
		controls.enableDamping = false;
		controls.screenSpacePanning = true;
		controls.minDistance = 0.5;
		controls.maxDistance = 12;
		controls.addEventListener( 'change', () => ( this.dirty = true ) );
		this.buttons.build( pkg, info, ( i ) => this.requestMotion( i ) );
		this.resize();
		this.updateButtons();

	}

	blockArrived( i, pkg ) {

		const t0 = performance.now();
		this.handleBlock( i, pkg );
		this.stats.arrival.record( performance.now() - t0 );

	}

	blockEvicted( i ) {

		this.view.dropBlock( i );
		this.state.evictions ++;
		this.state.blocksLoaded = this.pkg.loadedCount;
		this.state.residentBytes = this.pkg.residentBytes;
		this.player.replan();
		this.buttonsStale = true;

	}

	handleBlock( i, pkg ) {

		const state = this.state;
		const player = this.player;
		state.blocksLoaded = pkg.loadedCount;
		state.residentBytes = pkg.residentBytes;
		state.peakResidentBytes = Math.max( state.peakResidentBytes, pkg.residentBytes );
		state.bytes += pkg.manifest.blocks[ i ].bytes;
		this.view.addBlock( i );
		player.replan();
		const cloudBlock = player.cloudRef.block >= 0 ? player.cloudRef.block : player.jointRef.block;
		if ( ! this.shownFirst && pkg.hasBlock( cloudBlock ) && pkg.hasBlock( player.jointRef.block ) ) {

			this.shownFirst = true;
			this.placeCamera();
			this.drawFrame();
			state.firstFrameMs = performance.now();
			$( 'status' ).textContent = '';

		}

		if ( ! this.started && pkg.motionReady( 0 ) ) {

			this.started = true;
			state.phase = 'playing';
			state.playingMs = performance.now();
			this.last = performance.now();
			this.attract.lastTouch = performance.now();
			requestAnimationFrame( this.tick );
			this.wakeLock.hold();
			this.offline.register( location.href );

		}

		this.updateButtons();

	}

	placeCamera() {

		this.follow.aim( this.view, this.player, this.controls.target ); // in front of the figure, the orbit target on it
		this.controls.update();
		this.controls.saveState();

	}

	requestMotion( i ) {

		const { player, pkg, state } = this;
		if ( ! player ) return;
		const r = player.request( i );
		// a tap that outran the network (its route's blocks are not here): announce the switch with
		// the wait for them (switch-forecast.js), whose blocks are then fetched first
		const loading = ! r.ok && player.pending && player.canReach( i );
		const frames = loading ? this.forecast.announce( player, i, state.framesPlayed ) : r.frameWaitFrames;
		if ( ! loading ) this.forecast.clear();
		pkg.wake(); // the blocks along the new route come first
		const name = this.buttons.name( i );
		// the request's answer, in player steps from state.framesPlayed at the tap: until the figure
		// shows the target's first frame (frameWaitFrames, what the status counts down; with `loading`,
		// the forecast including blockWaitSeconds for the route's blocks), until its loop (waitFrames),
		// until the first transition starts (firstFrames); the route's motions (ids) and transitions
		// (indices). -1s when it cannot be reached (yet), or not foreseen
		state.lastRequest = { motion: pkg.manifest.motions[ i ].id, framesPlayed: state.framesPlayed, ok: r.ok, loading, waitFrames: r.waitFrames, waitSeconds: r.waitSeconds, frameWaitFrames: frames, frameWaitSeconds: frames >= 0 ? frames / player.fps : - 1, blockWaitSeconds: loading && frames >= 0 ? this.forecast.blockSeconds : 0, firstFrames: r.firstFrames, route: r.route.map( ( k ) => pkg.manifest.motions[ k ].id ), transitions: r.transitions };
		if ( ! player.canReach( i ) ) {

			$( 'status' ).textContent = this.t.unreachable( name );
			return;

		}

		state.pending = player.pending ? pkg.manifest.motions[ i ].id : null;
		this.buttons.pendingName = name;
		this.updateButtons();

	}

	updateButtons() {

		if ( this.player ) this.buttons.update( this.player, this.pkg, this.state, this.forecast );

	}

	drawFrame() {

		this.view.showFrame( this.player.cloudRef, this.player.jointRef, this.player.world );
		this.view.render();

	}

	tick( now ) {

		requestAnimationFrame( this.tick );
		const { player, pkg, state, view, stats } = this;
		this.attract.check( performance.now() ); // the clock touches are timed with (rAF's timestamp may lag it)
		const dt = Math.min( 0.25, ( now - this.last ) / 1000 );
		if ( this.last > 0 ) stats.gap.record( now - this.last );
		this.last = now;
		const t0 = performance.now();
		let stepped = false;
		if ( ! state.paused ) {

			this.acc += dt;
			const period = 1 / player.fps;
			let n = 0;
			while ( this.acc >= period && n < 4 ) {

				player.step();
				this.acc -= period;
				n ++;
				state.framesPlayed ++;
				stepped = true;

			}

			if ( n === 4 ) this.acc = 0; // a stalled tab does not fast-forward
			if ( stepped && state.framesPlayed % 15 === 0 ) pkg.wake(); // the current motion's blocks ahead of the figure come first

		}

		// the camera and its orbit target move along with the figure (the user's orbit and zoom kept)
		if ( this.follow.update( player.jointRef, player.world, dt, view.camera.position, this.controls.target ) ) this.dirty = true;

		if ( stepped || this.dirty ) {

			this.dirty = false;
			view.showFrame( player.cloudRef, player.jointRef, player.world );
			const t1 = performance.now();
			view.render();
			const t2 = performance.now();
			stats.script.record( t2 - t0 );
			stats.step.record( t1 - t0 );
			stats.render.record( t2 - t1 );

		}

		if ( stepped ) {

			state.motion = pkg.manifest.motions[ player.motion ].id;
			state.frame = player.frame;
			state.splice = player.splice;
			if ( this.buttonsStale || ( player.pending && now - this.statusTimer > 200 ) ) {

				this.statusTimer = now;
				this.buttonsStale = false;
				this.updateButtons();

			}

		}

	}

	resize() {

		if ( ! this.view ) return;
		const c = $( 'view' );
		this.view.resize( c.clientWidth, c.clientHeight );
		this.dirty = true;
		if ( ! this.started && this.shownFirst ) this.drawFrame();

	}

	setPaused( paused ) {

		this.state.paused = paused;
		$( 'pause' ).textContent = paused ? this.t.play : this.t.pause;
		if ( paused ) this.wakeLock.release();
		else this.wakeLock.hold();

	}

}

const app = new ViewerApp();
globalThis.kinegraph = viewerHandle( app );
app.start();

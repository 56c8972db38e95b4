// Kiosk mode in real headless Chromium against a real `kinegraph serve`: a scripted capture agent
// (the HTTP protocol of backend/docs/wire-format.md: heartbeat, commands, chunked capture upload),
// then the real one (kinegraph-capture kiosk with its synthetic camera), started and stopped from
// the editor; the take is watched live and lands in the library.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { createHash } from 'node:crypto';
import { mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ART, launch, litShare, pixels, REPO, signIn, startServer, stopServer, TOKEN } from './serve.mjs';
import { assertPageHeaders, watchCsp } from '../csp.mjs';

const CHUNK_FRAMES = 15; // frames per uploaded chunk

let server, browser;

before( async () => {

	mkdirSync( ART, { recursive: true } );
	server = await startServer();
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	await stopServer( server );

} );

/**
 * Wire-format chunks (npz) of a swinging 20-joint figure with a small cloud, made by numpy.
 *
 * In a child process awaited asynchronously: a spawnSync here blocked Node's event loop for as
 * long as Python took to start and import numpy — seconds on a busy machine or a fresh clone —
 * while the keep-alive connection of the fetch just before sat idle; past the server's keep-alive
 * timeout the server closed it, but Node could not see that until its loop ran again, so the
 * scripted agent's first heartbeat was written into the closed connection ("fetch failed: other
 * side closed").
 */
async function makeChunks( n ) {

	const code = `
import io, sys, base64, json, numpy as np
rng = np.random.default_rng(0)
F, J = ${ n * CHUNK_FRAMES }, 20
base = rng.normal(0, 0.25, (1, J, 3)) + np.array([0, 0.2, 2.5])
t = np.arange(F)[:, None, None]
joints = (base + 0.15 * np.sin(2 * np.pi * t / 30 + np.arange(3))).astype(np.float32)
out = []
for k in range(${ n }):
    a, b = k * ${ CHUNK_FRAMES }, (k + 1) * ${ CHUNK_FRAMES }
    counts = np.full(b - a, 300)
    pts = np.concatenate([joints[f, rng.integers(0, J, 300)] + rng.normal(0, 0.03, (300, 3)) for f in range(a, b)]).astype(np.float32)
    buf = io.BytesIO()
    np.savez(buf, timestamps_us=(np.arange(a, b) * 33333).astype(np.int64), joints=joints[a:b],
             joint_conf=np.full((b - a, J), 2, np.uint8), valid=np.ones(b - a, bool),
             points=pts, point_offsets=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64))
    out.append(base64.b64encode(buf.getvalue()).decode())
print(json.dumps(out))`;
	const py = spawn( join( REPO, '.venv/bin/python' ), [ '-c', code ], { stdio: [ 'ignore', 'pipe', 'pipe' ] } );
	let out = '', err = '';
	py.stdout.on( 'data', ( d ) => ( out += d ) );
	py.stderr.on( 'data', ( d ) => ( err += d ) );
	const status = await new Promise( ( ok ) => py.once( 'close', ok ) );
	assert.equal( status, 0, err );
	return JSON.parse( out ).map( ( b ) => Buffer.from( b, 'base64' ) );

}

/** Network failures (no HTTP answer) a request is retried after, as the real agent retries. */
const RETRIES = 5;

/**
 * A capture agent speaking the kiosk protocol; uploads one chunk per heartbeat while recording.
 *
 * Like the real one (capture-agent/kinegraph_capture/kiosk.py) it survives the network: a request
 * that gets no answer (the connection dropped) is sent again after a growing pause (every call of
 * the protocol is idempotent: client_capture_id, chunk numbers, command ids), and a heartbeat that
 * still fails is skipped; the loop never rejects. HTTP error answers are the server's, not the
 * network's: they end the loop and are reported by the test (`agent.failure`).
 */
class ScriptedAgent {

	constructor( base, token, chunks ) {

		this.base = base;
		this.token = token;
		this.chunks = chunks;
		this.state = 'idle';
		this.capture = null;
		this.seq = 0;
		this.log = [];
		this.stopped = false;
		this.retried = []; // network failures that were retried (for the failure messages)
		this.failure = null;

	}

	async call( method, path, body, headers = {} ) {

		const raw = body instanceof Uint8Array;
		let res;
		for ( let attempt = 0; ; attempt ++ ) {

			try {

				res = await fetch( this.base + '/api/v1' + path, {
					method,
					headers: { Authorization: `Bearer ${ this.token }`, ...( raw ? { 'Content-Type': 'application/octet-stream' } : body ? { 'Content-Type': 'application/json' } : {} ), ...headers },
					body: raw ? body : body ? JSON.stringify( body ) : undefined,
				} );
				break;

			} catch ( e ) {

				this.retried.push( `${ method } ${ path }: ${ e.message } (${ e.cause?.message ?? e.cause ?? '' })` );
				if ( attempt + 1 >= RETRIES || this.stopped ) throw e;
				await new Promise( ( r ) => setTimeout( r, 200 * 2 ** attempt ) );

			}

		}

		const text = await res.text();
		if ( ! res.ok ) throw Object.assign( new Error( `${ method } ${ path }: ${ res.status } ${ text }` ), { http: res.status } );
		return text ? JSON.parse( text ) : null;

	}

	async beat() {

		const info = this.capture ? { capture_id: this.capture, name: this.name } : {};
		const answer = await this.call( 'POST', '/agents/heartbeat', { name: 'kiosk 1', state: this.state, info } );
		for ( const cmd of answer.commands ) {

			this.log.push( cmd.action );
			if ( cmd.action === 'start' ) {

				this.name = cmd.args.name;
				const cap = await this.call( 'POST', '/captures', { name: cmd.args.name, fps: 30, joint_set: 'kinect_v1', client_capture_id: cmd.id } );
				this.capture = cap.id;
				this.seq = 0;
				this.state = 'recording';
				await this.call( 'POST', `/agents/commands/${ cmd.id }/result`, { status: 'done', capture_id: cap.id } );

			} else if ( cmd.action === 'stop' ) {

				await this.call( 'POST', `/captures/${ this.capture }/finish`, { last_seq: this.seq - 1 } );
				await this.call( 'POST', `/agents/commands/${ cmd.id }/result`, { status: 'done', capture_id: this.capture } );
				this.capture = null;
				this.state = 'idle';

			}

		}

		// one chunk per beat while recording (as long as the prepared chunks last)
		if ( this.state === 'recording' && this.seq < this.chunks.length ) {

			const data = this.chunks[ this.seq ];
			await this.call( 'PUT', `/captures/${ this.capture }/chunks/${ this.seq }`, new Uint8Array( data ), { 'X-Chunk-SHA256': createHash( 'sha256' ).update( data ).digest( 'hex' ) } );
			this.seq ++;

		}

	}

	run() {

		const loop = async () => {

			while ( ! this.stopped ) {

				try {

					await this.beat();

				} catch ( e ) {

					if ( e.http ) { // the server refused: a bug to report, not weather to ride out

						this.failure = e.message;
						return;

					}

					// the network still failed after the retries: skip this beat, as the real agent does

				}

				await new Promise( ( r ) => setTimeout( r, 300 ) );

			}

		};

		this.done = loop();
		return this;

	}

}

test( 'the operator starts a named take at the kiosk from the editor, watches it live, stops it; it lands in the library', { timeout: 90000 }, async () => {

	const admin = { Authorization: `Bearer ${ TOKEN }`, 'Content-Type': 'application/json' };
	const tok = await ( await fetch( `${ server.base }/api/v1/tokens`, { method: 'POST', headers: admin, body: JSON.stringify( { name: 'kiosk 1', kind: 'agent' } ) } ) ).json();
	const chunks = await makeChunks( 4 );
	const agent = new ScriptedAgent( server.base, tok.token, chunks ).run();
	const context = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale: 'ja-JP' } );
	const csp = await watchCsp( context ); // the editor works under its Content-Security-Policy (issue 13)
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	const why = () => `agent: failure ${ agent.failure }, retried ${ JSON.stringify( agent.retried ) }`;
	try {

		await assertPageHeaders( await page.goto( server.base + '/' ) );
		assert.equal( await page.textContent( '#sign-in-form button[type=submit]' ), 'サインイン', 'Japanese for a Japanese browser' );
		await signIn( page, server, { navigate: false } );
		await page.click( '#kiosk summary' );
		await page.waitForFunction( () => /kiosk 1/.test( document.querySelector( '#agent-select' ).textContent ) && ! document.querySelector( '#take-start' ).disabled );
		await page.fill( '#take-name', 'arm circles' );
		await page.click( '#take-start' );
		// live: the newest frame is drawn while chunks arrive
		await page.waitForFunction( () => Number( document.querySelector( '#live-canvas' ).dataset.frames || 0 ) >= 30, null, { timeout: 20000 } );
		assert.match( await page.textContent( '#take-status' ), /arm circles/ );
		await page.waitForTimeout( 300 );
		const live = await pixels( page, await page.locator( '#live-canvas' ).screenshot() );
		assert.ok( litShare( live ) > 0.002, 'the live figure is drawn' );
		await page.screenshot( { path: join( ART, '8-kiosk-recording.png' ) } );
		await page.waitForFunction( () => ! document.querySelector( '#take-stop' ).disabled );
		await page.waitForFunction( () => Number( document.querySelector( '#live-canvas' ).dataset.frames || 0 ) >= 60, null, { timeout: 20000 } );
		await page.click( '#take-stop' );
		await page.waitForSelector( '#motion-table tr[data-id]', { timeout: 30000 } );
		const row = page.locator( '#motion-table tr[data-id]', { hasText: 'arm circles' } );
		assert.equal( await row.count(), 1 );
		assert.equal( ( await row.locator( 'td' ).nth( 1 ).textContent() ).trim(), String( 4 * CHUNK_FRAMES ), 'every uploaded frame is in the motion' );
		assert.deepEqual( agent.log, [ 'start', 'stop' ] );
		assert.equal( ( await row.locator( 'td' ).nth( 4 ).textContent() ).trim(), ( 4 * CHUNK_FRAMES * 300 ).toLocaleString( 'ja-JP' ), 'its cloud too' );
		// the stored take plays in 3D with its cloud
		await row.locator( 'button' ).first().click();
		await page.waitForFunction( () => /\d+ \/ 60/.test( document.querySelector( '#motion-caption' ).textContent ) );
		await page.waitForTimeout( 300 );
		const played = await pixels( page, await page.locator( '#motion-canvas' ).screenshot() );
		assert.ok( litShare( played ) > 0.002, 'cloud and skeleton drawn' );
		await page.screenshot( { path: join( ART, '9-kiosk-stored.png' ) } );
		assert.deepEqual( errors, [] );
		assert.deepEqual( csp, [], 'no CSP violation in the editor (kiosk panel, live view)' );
		assert.equal( agent.failure, null, why() );

	} catch ( e ) {

		throw new Error( `${ e.message }; ${ why() }`, { cause: e } );

	} finally {

		agent.stopped = true; // the agent stops before the server does (after())
		await agent.done;
		await context.close();

	}

} );

test( 'a keep-alive connection idle for 6 s while the client was busy is still usable (the server keeps idle connections longer than clients do)', { timeout: 60000 }, async () => {

	// What made the scripted agent fail on a busy machine: the server closed a connection idle for
	// 5 s while Node's event loop was blocked, and Node reused it as soon as the loop ran again. The
	// server now keeps idle connections for KINEGRAPH_KEEP_ALIVE_SECONDS (20 s), longer than Node's
	// fetch (4 s) and httpx (5 s) keep them, so the client always drops them first.
	// (twice: on the server's old 5 s timeout the first round passed on a new connection, the second
	// failed on the reused one: "other side closed")
	const me = () => fetch( `${ server.base }/api/v1/tokens/me`, { headers: { Authorization: `Bearer ${ TOKEN }` } } );
	for ( const round of [ 1, 2 ] ) {

		const first = await me();
		assert.equal( first.status, 200 );
		await first.text();
		spawnSync( 'sleep', [ '6' ] ); // the event loop blocked (as a synchronous child process blocks it), not a wait
		const again = await me().catch( ( e ) => assert.fail( `round ${ round }: the reused connection was closed: ${ e.message } (${ e.cause?.message })` ) );
		assert.equal( again.status, 200 );
		await again.text();

	}

} );

test( 'the real capture agent (kinegraph-capture kiosk, synthetic camera) records a take started and stopped from the editor', { timeout: 120000 }, async () => {

	const admin = { Authorization: `Bearer ${ TOKEN }`, 'Content-Type': 'application/json' };
	const tok = await ( await fetch( `${ server.base }/api/v1/tokens`, { method: 'POST', headers: admin, body: JSON.stringify( { name: 'hall', kind: 'agent' } ) } ) ).json();
	const spool = mkdtempSync( join( tmpdir(), 'kinegraph-editor-spool-' ) );
	const agent = spawn( join( REPO, '.venv/bin/kinegraph-capture' ), [ 'kiosk', '--source', 'synthetic', '--kiosk-name', 'hall', '--server', server.base, '--token', tok.token, '--spool', spool, '--chunk-frames', '15' ], { stdio: [ 'ignore', 'ignore', 'pipe' ] } );
	let log = '';
	agent.stderr.on( 'data', ( d ) => ( log = ( log + d ).slice( - 4000 ) ) );
	const context = await browser.newContext( { viewport: { width: 1400, height: 1000 }, locale: 'en-US' } );
	const page = await context.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	try {

		await signIn( page, server );
		await page.click( '#kiosk summary' );
		await page.waitForFunction( () => /hall \(online\)/.test( document.querySelector( '#agent-select' ).textContent ), null, { timeout: 30000 } ).catch( ( e ) => {

			throw new Error( `${ e.message }; agent log: ${ log }` );

		} );
		await page.selectOption( '#agent-select', { label: 'hall (online)' } );
		await page.waitForFunction( () => ! document.querySelector( '#take-start' ).disabled );
		await page.fill( '#take-name', 'side bend' );
		await page.click( '#take-start' );
		await page.waitForFunction( () => Number( document.querySelector( '#live-canvas' ).dataset.frames || 0 ) >= 45, null, { timeout: 30000 } );
		await page.waitForTimeout( 300 );
		const live = await pixels( page, await page.locator( '#live-canvas' ).screenshot() );
		assert.ok( litShare( live ) > 0.002, 'the live cloud is drawn' );
		await page.screenshot( { path: join( ART, '8b-kiosk-real-agent.png' ) } );
		await page.waitForFunction( () => ! document.querySelector( '#take-stop' ).disabled );
		await page.click( '#take-stop' );
		const row = page.locator( '#motion-table tr[data-id]', { hasText: 'side bend' } );
		await row.waitFor( { timeout: 60000 } );
		const frames = Number( await row.locator( 'td' ).nth( 1 ).textContent() );
		assert.ok( frames >= 45, `${ frames } frames recorded` );
		// a large cloud plays its first frames with the cloud
		await row.locator( 'button' ).first().click();
		await page.waitForFunction( () => /\d+ \/ \d+/.test( document.querySelector( '#motion-caption' ).textContent ), null, { timeout: 30000 } );
		await page.waitForTimeout( 300 );
		const played = await pixels( page, await page.locator( '#motion-canvas' ).screenshot() );
		assert.ok( litShare( played ) > 0.005, 'the recorded cloud plays' );
		await page.screenshot( { path: join( ART, '9b-kiosk-real-take.png' ) } );
		assert.deepEqual( errors, [] );

	} finally {

		await context.close();
		if ( agent.exitCode === null ) {

			const exited = new Promise( ( r ) => agent.once( 'exit', r ) );
			agent.kill( 'SIGTERM' );
			const t = setTimeout( () => agent.kill( 'SIGKILL' ), 10000 );
			await exited;
			clearTimeout( t );

		}

		rmSync( spool, { recursive: true, force: true } );

	}

} );

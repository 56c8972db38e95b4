// A GLB made by `kinegraph export` checked by the Khronos glTF validator and opened by three.js'
// GLTFLoader in real headless Chromium: the skinned figure plays a loop clip through AnimationMixer
// and the pixels change between frames.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, readFileSync, rmSync, existsSync, writeFileSync } from 'node:fs';
import { createServer } from 'node:http';
import { tmpdir } from 'node:os';
import { dirname, join, normalize, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { launch } from '../chromium.mjs';
import validator from 'gltf-validator';

const REPO = resolve( dirname( fileURLToPath( import.meta.url ) ), '../../..' );
const ART = join( REPO, 'artifacts', 'export' );
const DATASETS = process.env.KINEGRAPH_DATASETS || resolve( REPO, '..', 'shared', 'datasets' );
const THREE = join( REPO, 'viewer', 'node_modules', 'three' );
const TAKES = [ join( DATASETS, 'kinect_v1', 'msrc12', 'P1_1_1_p06.csv' ),
	join( DATASETS, 'kinect_v1', 'kindergator', 'POSE-p565_06-Raise-your-arm-to-one-side-1469182494249.csv' ) ];

const PAGE = `<!doctype html><html><body style="margin:0">
<script type="importmap">{ "imports": { "three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/" } }</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
const renderer = new THREE.WebGLRenderer( { antialias: false, preserveDrawingBuffer: true } );
renderer.setSize( 320, 320 );
document.body.append( renderer.domElement );
const gltf = await new GLTFLoader().loadAsync( '/model.glb' );
const scene = new THREE.Scene();
scene.background = new THREE.Color( 0x000000 );
scene.add( new THREE.HemisphereLight( 0xffffff, 0x444444, 3 ), gltf.scene );
let skinned = null;
gltf.scene.traverse( ( o ) => { if ( o.isSkinnedMesh ) skinned = o; } );
const box = new THREE.Box3().setFromObject( gltf.scene );
const c = box.getCenter( new THREE.Vector3() );
const camera = new THREE.PerspectiveCamera( 40, 1, 0.1, 100 );
camera.position.set( c.x, c.y, c.z + 4.5 );
camera.lookAt( c );
const mixer = new THREE.AnimationMixer( gltf.scene );
window.kg = {
	clips: gltf.animations.map( ( a ) => ( { name: a.name, duration: a.duration, tracks: a.tracks.length } ) ),
	bones: skinned ? skinned.skeleton.bones.map( ( b ) => b.name ) : [],
	vertices: skinned ? skinned.geometry.attributes.position.count : 0,
	play( name ) { mixer.clipAction( THREE.AnimationClip.findByName( gltf.animations, name ) ).play(); },
	frame( t ) {
		mixer.setTime( t );
		gltf.scene.updateMatrixWorld( true );
		renderer.render( scene, camera );
		const hand = gltf.scene.getObjectByName( 'HandLeft' ).getWorldPosition( new THREE.Vector3() );
		return { png: renderer.domElement.toDataURL( 'image/png' ), hand: hand.toArray() };
	},
};
document.title = 'ready';
</script></body></html>`;

let work, server, browser, base, machine;

before( async () => {

	for ( const p of [ THREE, ...TAKES ] ) {

		if ( ! existsSync( p ) ) {

			if ( process.env.CI === 'true' ) throw new Error( `${ p } is missing` );
			return;

		}

	}

	work = mkdtempSync( join( tmpdir(), 'kinegraph-gltf-' ) );
	const kg = join( REPO, '.venv', 'bin', 'kinegraph' );
	let r = spawnSync( kg, [ 'build', ...TAKES, '--out', join( work, 'graph' ) ] );
	assert.equal( r.status, 0, String( r.stderr ) );
	r = spawnSync( kg, [ 'export', join( work, 'graph' ), '--format', 'glb', '--out', join( work, 'model.glb' ) ] );
	assert.equal( r.status, 0, String( r.stderr ) );
	machine = JSON.parse( readFileSync( join( work, 'model.statemachine.json' ), 'utf8' ) );
	server = createServer( ( req, res ) => {

		const url = new URL( req.url, 'http://x' );
		let path = null, type = 'application/octet-stream';
		if ( url.pathname === '/' ) {

			res.writeHead( 200, { 'Content-Type': 'text/html; charset=utf-8' } );
			return res.end( PAGE );

		}

		if ( url.pathname === '/model.glb' ) path = join( work, 'model.glb' );
		else if ( url.pathname.startsWith( '/three/' ) ) {

			const rel = normalize( decodeURIComponent( url.pathname.slice( 7 ) ) );
			if ( ! rel.startsWith( '..' ) ) path = join( THREE, rel );
			type = 'text/javascript';

		}

		if ( ! path || ! existsSync( path ) ) {

			res.writeHead( 404 );
			return res.end();

		}

		res.writeHead( 200, { 'Content-Type': type } );
		res.end( readFileSync( path ) );

	} );
	await new Promise( ( ok ) => server.listen( 0, '127.0.0.1', ok ) );
	base = `http://127.0.0.1:${ server.address().port }`;
	browser = await launch();

} );

after( async () => {

	if ( browser ) await browser.close();
	if ( server ) await new Promise( ( ok ) => {

		server.closeAllConnections();
		server.close( ok );

	} );
	if ( work ) rmSync( work, { recursive: true, force: true } );

} );

function changed( a, b ) {

	let n = 0;
	for ( let i = 0; i < a.length; i += 4 ) if ( Math.abs( a[ i ] - b[ i ] ) + Math.abs( a[ i + 1 ] - b[ i + 1 ] ) + Math.abs( a[ i + 2 ] - b[ i + 2 ] ) > 30 ) n ++;
	return n;

}

async function rgba( page, dataUrl ) {

	return page.evaluate( async ( src ) => {

		const img = new Image();
		img.src = src;
		await img.decode();
		const c = document.createElement( 'canvas' );
		c.width = img.width;
		c.height = img.height;
		const ctx = c.getContext( '2d' );
		ctx.drawImage( img, 0, 0 );
		return Array.from( ctx.getImageData( 0, 0, c.width, c.height ).data );

	}, dataUrl );

}

test( 'the Khronos glTF validator finds no error, warning or note in the GLB', async ( t ) => {

	if ( ! work ) return t.skip( 'the real recordings or three.js are missing' );
	const report = await validator.validateBytes( new Uint8Array( readFileSync( join( work, 'model.glb' ) ) ), { maxIssues: 50 } );
	const { numErrors, numWarnings, numInfos, messages } = report.issues;
	console.log( `glTF validator: ${ numErrors } errors, ${ numWarnings } warnings, ${ numInfos } infos; ${ report.info.animationCount } animations, ${ report.info.totalVertexCount } vertices, skins: ${ report.info.hasSkins }` );
	assert.deepEqual( { numErrors, numWarnings, numInfos }, { numErrors: 0, numWarnings: 0, numInfos: 0 }, JSON.stringify( messages.slice( 0, 10 ) ) );
	assert.equal( report.info.animationCount, machine.clips.length );
	assert.equal( report.info.hasSkins, true );

} );

test( 'three.js GLTFLoader loads the GLB and AnimationMixer plays a loop clip', { timeout: 120000 }, async ( t ) => {

	if ( ! browser ) return t.skip( 'the real recordings or three.js are missing' );
	const page = await browser.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( e.message ) );
	await page.goto( base + '/' );
	await page.waitForFunction( () => document.title === 'ready', null, { timeout: 60000 } );
	const info = await page.evaluate( () => ( { clips: window.kg.clips, bones: window.kg.bones, vertices: window.kg.vertices } ) );
	assert.equal( info.bones.length, 20 );
	assert.ok( info.bones.includes( 'HipCenter' ) && info.bones.includes( 'HandLeft' ) );
	assert.ok( info.vertices > 1000, 'a skinned body mesh' );
	const names = info.clips.map( ( c ) => c.name );
	for ( const c of machine.clips ) {

		const got = info.clips.find( ( x ) => x.name === c.name );
		assert.ok( got, `clip ${ c.name } in the GLB` );
		assert.ok( Math.abs( got.duration - ( c.frames - 1 ) / machine.fps ) < 1e-3, `${ c.name } lasts its frames` );
		assert.equal( got.tracks, 21 ); // a rotation per joint and the root's translation

	}

	assert.ok( names.includes( 'loop_m1' ) && names.some( ( n ) => n.startsWith( 'transition_' ) ) );
	const loop = machine.states.find( ( s ) => s.name === 'loop_m1' );
	await page.evaluate( () => window.kg.play( 'loop_m1' ) );
	const a = await page.evaluate( () => window.kg.frame( 0 ) );
	const b = await page.evaluate( ( t ) => window.kg.frame( t ), loop.duration_s / 2 );
	mkdirSync( ART, { recursive: true } );
	writeFileSync( join( ART, 'gltf-loop-start.png' ), Buffer.from( a.png.split( ',' )[ 1 ], 'base64' ) );
	writeFileSync( join( ART, 'gltf-loop-half.png' ), Buffer.from( b.png.split( ',' )[ 1 ], 'base64' ) );
	const pa = await rgba( page, a.png ), pb = await rgba( page, b.png );
	const lit = pa.filter( ( v, i ) => i % 4 === 0 && ( v > 20 || pa[ i + 1 ] > 20 || pa[ i + 2 ] > 20 ) ).length;
	const moved = changed( pa, pb );
	console.log( `GLTFLoader: ${ info.clips.length } clips, ${ info.bones.length } bones, ${ info.vertices } vertices; figure covers ${ lit } px, ${ moved } px change half a loop later; hand moved ${ Math.hypot( a.hand[ 0 ] - b.hand[ 0 ], a.hand[ 1 ] - b.hand[ 1 ], a.hand[ 2 ] - b.hand[ 2 ] ).toFixed( 3 ) } m` );
	assert.ok( lit > 500, 'the figure is drawn' );
	assert.ok( moved > 100, 'the pixels change while the clip plays' );
	assert.ok( Math.hypot( a.hand[ 0 ] - b.hand[ 0 ], a.hand[ 1 ] - b.hand[ 1 ], a.hand[ 2 ] - b.hand[ 2 ] ) > 0.05, 'the hand moves' );
	assert.deepEqual( errors, [] );

} );

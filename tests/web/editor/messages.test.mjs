// Server messages in the editor's languages (issue 15, item 2): every message code the server can
// send (backend/kinegraph/messages.py, read through Python) has an English and a Japanese text in
// frontend/src/server-messages.js that uses its parameters; the editor has no code the server
// does not know. Fails when a code is added on one side only.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { SERVER_MESSAGES, serverText, jobErrorText } from '../../../frontend/src/server-messages.js';

const REPO = resolve( dirname( fileURLToPath( import.meta.url ) ), '../../..' );
const JAPANESE = /[\u3040-\u30ff\u4e00-\u9fff]/;
const NUMERIC = new Set( [ 'limit', 'frames', 'start', 'stop', 'from_frame', 'to_frame', 'loop_end', 'cost_per_joint', 'threshold_ratio', 'blend_s', 'missing', 'pairs_count' ] );
const LISTS = new Set( [ 'ids', 'animations', 'fields', 'missing_joints' ] );

function serverCodes() {

	const py = spawnSync( join( REPO, '.venv/bin/python' ), [ '-c', 'import json, string\nfrom kinegraph.messages import CODES\nprint(json.dumps({c: sorted({f for _, f, _, _ in string.Formatter().parse(t) if f}) for c, t in CODES.items()}))' ], { encoding: 'utf8' } );
	assert.equal( py.status, 0, py.stderr );
	return JSON.parse( py.stdout );

}

// sample parameters of a code from its English template's fields (numbers, lists, or a distinct word)
function sample( code, fields ) {

	const p = {};
	for ( const f of fields ) {

		if ( f === 'pairs' && code === 'health.no_way' ) p[ f ] = [ [ 'm1', 'm2' ], [ 'm2', 'm3' ] ];
		else if ( f === 'missing' && code === 'body.missing_joints' ) p[ f ] = [ 'HandLeft', 'FootRight' ];
		else if ( f === 'pairs' || NUMERIC.has( f ) ) p[ f ] = 7;
		else if ( LISTS.has( f ) ) p[ f ] = [ 'a1', 'b2' ];
		else p[ f ] = `${ f }X`;

	}

	return p;

}

test( 'every server message code has an English and a Japanese text that use its parameters', () => {

	const codes = serverCodes();
	assert.ok( Object.keys( codes ).length >= 40, 'the catalogue was read' );
	const missing = [];
	for ( const [ code, fields ] of Object.entries( codes ) ) {

		for ( const lang of [ 'en', 'ja' ] ) {

			const f = SERVER_MESSAGES[ lang ][ code ];
			if ( typeof f !== 'function' ) {

				missing.push( `${ lang }: ${ code }` );
				continue;

			}

			const params = sample( code, fields );
			const out = f( params );
			assert.equal( typeof out, 'string', `${ lang } ${ code }` );
			assert.ok( out.length > 0 && ! /undefined|\[object/.test( out ), `${ lang } ${ code }: ${ out }` );
			if ( lang === 'ja' ) assert.match( out, JAPANESE, `ja ${ code } is Japanese: ${ out }` );
			// every word-like parameter shows in the text (ja may say a job status or a resource in Japanese)
			for ( const [ k, v ] of Object.entries( params ) ) {

				if ( typeof v !== 'string' || ( lang === 'ja' && ( k === 'what' || k === 'status' ) ) ) continue;
				assert.ok( out.includes( v ), `${ lang } ${ code } does not show ${ k }: ${ out }` );

			}

		}

	}

	assert.deepEqual( missing, [], 'codes without a translation' );
	const stale = Object.keys( SERVER_MESSAGES.en ).concat( Object.keys( SERVER_MESSAGES.ja ) ).filter( ( c ) => ! ( c in codes ) );
	assert.deepEqual( [ ...new Set( stale ) ], [], 'translations of codes the server does not send' );

} );

test( 'an answer or a job is shown by its code, and by the server\'s English without one', () => {

	const answer = { detail: "no motion with id 'x'", code: 'not_found', params: { what: 'motion', id: 'x' } };
	assert.equal( serverText( answer, 'ja' ), 'ID「x」のモーションは見つかりません。' );
	assert.equal( serverText( answer, 'en' ), 'There is no motion with id “x”.' );
	assert.equal( serverText( { detail: 'a sentence from an older server' }, 'ja' ), 'a sentence from an older server' );
	assert.equal( serverText( { detail: 'newer', code: 'some.future_code', params: {} }, 'ja' ), 'newer' );
	assert.match( jobErrorText( { status: 'failed', error: 'x', error_code: 'job.animation_deleted', error_params: {} }, 'ja' ), /削除されました/ );
	assert.equal( jobErrorText( { status: 'failed', error: 'plain English' }, 'ja' ), 'plain English' );

} );

test( 'health messages in English read as the server\'s own warnings', () => {

	// a real build (the paper preset on two synthetic motions leaves warnings), its health as graph.json has it
	const py = spawnSync( join( REPO, '.venv/bin/python' ), [ '-c', [
		'import json',
		'from kinegraph.motion.synth.synthetic import demo_motions',
		'from kinegraph.motion.params import preset',
		'from kinegraph.motion.pipeline import build_graph',
		'print(json.dumps(build_graph(demo_motions()[:3], preset("paper")).to_json()["health"]))',
	].join( '\n' ) ], { encoding: 'utf8' } );
	assert.equal( py.status, 0, py.stderr );
	const health = JSON.parse( py.stdout.trim().split( '\n' ).pop() );
	assert.ok( health.warnings.length > 0 );
	assert.deepEqual( health.messages.map( ( m ) => serverText( m, 'en' ) ), health.warnings );
	for ( const m of health.messages ) assert.match( serverText( m, 'ja' ), JAPANESE );

} );

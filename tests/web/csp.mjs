// Content-Security-Policy checks shared by the editor's and the viewer's browser tests (issue 13,
// case 10): every violation a page (or its workers) reports is recorded, and the security headers
// of an HTML answer are asserted.
import assert from 'node:assert/strict';

/**
 * Record CSP violations of every page of `context` (the `securitypolicyviolation` event, in pages
 * and in their workers, and Chromium's console reports of refused loads). Returns the list, which
 * the test asserts to be empty at its end.
 */
export async function watchCsp( context ) {

	const violations = [];
	await context.exposeBinding( '__cspViolation', ( _source, v ) => violations.push( v ) );
	await context.addInitScript( () => {

		self.addEventListener( 'securitypolicyviolation', ( e ) => {

			self.__cspViolation?.( `${ e.violatedDirective } blocked ${ e.blockedURI || 'inline' } (${ e.sourceFile }:${ e.lineNumber })` );

		} );

	} );
	const onConsole = ( msg ) => {

		if ( /Content Security Policy/i.test( msg.text() ) ) violations.push( msg.text() );

	};

	context.on( 'page', ( page ) => {

		page.on( 'console', onConsole );
		page.on( 'worker', ( w ) => w.on( 'console', onConsole ) );

	} );
	for ( const page of context.pages() ) page.on( 'console', onConsole );
	return violations;

}

/** Assert the security headers of an HTML page's answer (a playwright Response or fetch Response). */
export async function assertPageHeaders( response ) {

	const h = typeof response.allHeaders === 'function' ? await response.allHeaders() : Object.fromEntries( response.headers );
	const csp = h[ 'content-security-policy' ] || '';
	assert.match( csp, /default-src 'self'/, `a CSP on ${ typeof response.url === 'function' ? response.url() : response.url }: ${ csp }` );
	assert.match( csp, /frame-ancestors 'none'/ );
	assert.doesNotMatch( csp, /unsafe-inline|unsafe-eval/ );
	assert.equal( h[ 'x-content-type-options' ], 'nosniff' );
	assert.equal( h[ 'x-frame-options' ], 'DENY' );
	assert.equal( h[ 'referrer-policy' ], 'no-referrer' );

}

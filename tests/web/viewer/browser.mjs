// Headless Chromium for the viewer's browser tests and benchmark (../chromium.mjs), and a tablet's page.
export { ARGS, CHROMIUM, launch } from '../chromium.mjs';

/** A tablet: 1024 x 768 landscape (or portrait), touch, mobile viewport. */
export function tabletContext( browser, { portrait = false, locale = 'en-US' } = {} ) {

	return browser.newContext( {
		viewport: portrait ? { width: 768, height: 1024 } : { width: 1024, height: 768 },
		deviceScaleFactor: 1,
		hasTouch: true,
		isMobile: true,
		locale,
		serviceWorkers: 'allow',
	} );

}

/**
 * The viewer benchmarks' tablet: `url` opened on a tablet page with the network throttled to
 * 50 Mbit/s and 20 ms latency (CDP Network.emulateNetworkConditions); resolves once the first
 * frame is drawn and playing has started (each within `timeout` ms): { context, page, cdp }.
 */
export async function throttledTablet( browser, url, timeout = 60000 ) {

	const context = await tabletContext( browser );
	const page = await context.newPage();
	const cdp = await context.newCDPSession( page );
	await cdp.send( 'Network.enable' );
	await cdp.send( 'Network.emulateNetworkConditions', { offline: false, latency: 20, downloadThroughput: 50e6 / 8, uploadThroughput: 50e6 / 8 } );
	await page.goto( url );
	await page.waitForFunction( () => globalThis.kinegraph && globalThis.kinegraph.state.firstFrameMs !== null, null, { timeout } );
	await page.waitForFunction( () => globalThis.kinegraph.state.phase === 'playing', null, { timeout } );
	return { context, page, cdp };

}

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

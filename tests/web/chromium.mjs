// Headless Chromium for the browser tests: Debian's /usr/bin/chromium (or $CHROMIUM) driven by
// playwright-core with the flags the project's machines need (WebGL then runs on SwiftShader;
// never --disable-software-rasterizer).
import { chromium } from 'playwright-core';

export const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
export const ARGS = [ '--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run' ];

/** Launch headless Chromium (extra flags appended). */
export function launch( extraArgs = [] ) {

	return chromium.launch( { executablePath: CHROMIUM, args: [ ...ARGS, ...extraArgs ] } );

}

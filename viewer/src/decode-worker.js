// Decodes viewer-package blocks off the page's main thread (module worker).
//
// A 30-frame block of 20,000-point frames takes 6-19 ms to expand (Morton varints, palette
// colours): on the main thread that delayed a frame whenever a block arrived. Message in:
// { id, manifest (first message only), index, buffer (transferred) }; out: { id, buffer,
// positions, colors } with every array transferred back, or { id, error }.

import { decodeBlock } from './codec.js';

let manifest = null;

self.onmessage = ( event ) => {

	const { id, index, buffer } = event.data;
	if ( event.data.manifest ) manifest = event.data.manifest;
	try {

		const { positions, colors } = decodeBlock( manifest, index, buffer );
		const transfer = [ buffer ];
		// decoded arrays have their own buffers; raw ones are views of `buffer`
		if ( positions.buffer !== buffer ) transfer.push( positions.buffer );
		if ( colors && colors.buffer !== buffer ) transfer.push( colors.buffer );
		self.postMessage( { id, buffer, positions, colors }, transfer );

	} catch ( err ) {

		self.postMessage( { id, error: err.message, buffer }, [ buffer ] );

	}

};

// The viewer's QR scanner panel: the camera reads a code and, when it is a kinegraph viewer link,
// the page goes there.

import { QrScanner, viewerUrlOf } from './qr.js';

const $ = ( id ) => document.getElementById( id );

/** Open the panel (`t`: the messages of the page's language); returns the running QrScanner. */
export function openScanner( t ) {

	$( 'scanner' ).hidden = false;
	$( 'scanner-text' ).textContent = t.scanHint;
	const scanner = new QrScanner( $( 'scanner-video' ), ( text ) => {

		const url = viewerUrlOf( text, location.href );
		if ( url ) {

			scanner.stop();
			location.href = url;

		} else {

			$( 'scanner-text' ).textContent = t.scanNotOurs;

		}

	} );
	scanner.start().catch( () => {

		$( 'scanner-text' ).textContent = t.scanNoCamera;

	} );
	return scanner;

}

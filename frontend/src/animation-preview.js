// AnimationPreview: the current version played as the tablet plays it — the viewer's GraphPlayer
// state machine over the same package, drawn by the viewer's CloudView, with one button per motion.
// The camera follows the figure over the floor as the viewer's does (the viewer's FigureFollow).

import { Vector3 } from 'three';
import { GraphPlayer } from 'kinegraph-player';
import { CloudView } from 'kinegraph-cloud-view';
import { FigureFollow, figureOnScreen } from 'kinegraph-follow';
import { $, el } from './dom.js';
import { t } from './i18n.js';

export class AnimationPreview {

	constructor( editor, canvas, buttons, status ) {

		this.editor = editor;
		this.canvas = canvas;
		this.buttons = buttons;
		this.status = status;
		this.player = null;
		this.view = null;
		this.follow = null;
		this.target = new Vector3(); // what the camera looks at
		this.raf = 0;
		this.last = 0;
		this.lastTick = 0;
		this.tick = this.tick.bind( this );
		editor.signals.packageLoaded.add( ( pkg ) => this.load( pkg ) );

	}

	load( pkg ) {

		cancelAnimationFrame( this.raf );
		if ( this.view ) this.view.dispose();
		this.player = new GraphPlayer( pkg );
		this.view = new CloudView( pkg, this.canvas );
		this.view.showSkeleton = true;
		this.follow = new FigureFollow( this.player.pkg );
		pkg.manifest.blocks.forEach( ( _b, i ) => this.view.addBlock( i ) );
		this.buttons.textContent = '';
		pkg.manifest.motions.forEach( ( mo, i ) => {

			this.buttons.append( el( 'button', { type: 'button', dataset: { index: String( i ) }, onclick: () => this.request( i ) }, mo.name || mo.id ) );

		} );
		this.aimed = false;
		this.last = this.lastTick = performance.now();
		this.raf = requestAnimationFrame( this.tick );

	}

	request( i ) {

		const r = this.player.request( i );
		const name = this.player.manifest.motions[ i ].name;
		if ( r.ok ) {

			this.status.textContent = `→ ${ name }: ${ r.waitSeconds.toFixed( 2 ) } s`;

		} else {

			// no route from here (the tablet's button would be disabled): the preview jumps there
			this.player.reset( i );
			this.aimed = false; // in front of the figure again (reset puts it back at its own place)
			this.status.textContent = t( 'previewJump', name );

		}

	}

	/** The shown figure's centre (world) and where it is on screen: { centre, ndc, camera } (tests). */
	figureOnScreen() {

		return this.view && this.player ? figureOnScreen( this.view, this.player ) : null;

	}

	tick( now ) {

		const p = this.player;
		if ( ! p || ! this.canvas.isConnected ) return;
		const period = 1000 / p.fps;
		const dt = Math.min( 0.25, Math.max( 0, now - this.lastTick ) / 1000 );
		this.lastTick = now;
		let n = 0;
		while ( now - this.last >= period && n < 4 ) {

			p.step();
			this.last += period;
			n ++;

		}

		if ( now - this.last > 1000 ) this.last = now; // after a hidden tab: do not race to catch up
		// the camera moves along with the figure (floor alignment makes it wander)
		const followed = this.aimed && this.follow.update( p.jointRef, p.world, dt, this.view.camera.position, this.target );
		if ( this.canvas.clientWidth && ( n || followed || ! this.aimed ) ) {

			const c = this.canvas;
			if ( c.width !== c.clientWidth ) this.view.resize( c.clientWidth, c.clientHeight );
			this.view.showFrame( p.cloudRef, p.jointRef, p.world );
			if ( ! this.aimed && this.view.hasFrame ) {

				this.follow.aim( this.view, p, this.target ); // in front of the figure, as the tablet places it
				this.aimed = true;

			}

			this.view.render();
			const here = p.heading;
			for ( const b of this.buttons.children ) {

				const i = Number( b.dataset.index );
				b.classList.toggle( 'current', i === here && ! p.pending );
				b.classList.toggle( 'pending', p.pending && i === p.target );

			}

			$( 'player-canvas' ).dataset.motion = p.manifest.motions[ p.motion ].id;

		}

		this.raf = requestAnimationFrame( this.tick );

	}

}

// AnimationsPanel: the animations (open, build), a form for a new one (motions, preset,
// parameter overrides) and the running job's progress, stage by stage.

import { jobErrorText } from './server-messages.js';
import { $, el } from './dom.js';
import { t } from './i18n.js';

/** Leaves of a nested params object as [dotted name, value] (the preset's own name left out). */
export function flatten( params, prefix = '' ) {

	const out = [];
	for ( const [ k, v ] of Object.entries( params ) ) {

		if ( ! prefix && k === 'name' ) continue;
		if ( v && typeof v === 'object' && ! Array.isArray( v ) ) out.push( ...flatten( v, prefix + k + '.' ) );
		else out.push( [ prefix + k, v ] );

	}

	return out;

}

/** The overrides (dotted name -> value) of `values` that differ from the preset's `defaults`. */
export function overridesOf( defaults, values ) {

	const base = Object.fromEntries( flatten( defaults ) );
	const out = {};
	for ( const [ k, v ] of Object.entries( values ) ) if ( JSON.stringify( base[ k ] ) !== JSON.stringify( v ) ) out[ k ] = v;
	return out;

}

export class AnimationsPanel {

	constructor( editor, app ) {

		this.editor = editor;
		this.app = app;
		this.presets = null;
		$( 'animation-form' ).addEventListener( 'submit', ( e ) => {

			e.preventDefault();
			this.create();

		} );
		$( 'animation-preset' ).addEventListener( 'change', () => this.renderParams() );
		$( 'animation-new' ).addEventListener( 'click', () => this.edit( null ) );
		$( 'job-cancel' ).addEventListener( 'click', () => this.job && editor.api.request( 'POST', `/jobs/${ this.job.id }/cancel` ).catch( ( err ) => editor.signals.message.dispatch( err.message, 'error' ) ) );
		this.editing = null; // the animation whose settings the form shows, or null: a new one
		this.job = null;
		editor.signals.motionsChanged.add( () => this.renderMotions() );
		editor.signals.animationsChanged.add( () => this.renderList() );

	}

	async refresh() {

		if ( ! this.presets ) {

			this.presets = await this.editor.api.presets();
			this.renderParams();

		}

		this.editor.animations = await this.editor.api.animations();
		this.editor.signals.animationsChanged.dispatch( this.editor.animations );

	}

	renderMotions() {

		const box = $( 'animation-motions' );
		const checked = new Set( [ ...box.querySelectorAll( 'input:checked' ) ].map( ( i ) => i.value ) );
		box.textContent = '';
		for ( const m of this.editor.motions ) {

			box.append( el( 'label', {}, el( 'input', { type: 'checkbox', value: m.id, checked: checked.has( m.id ) } ), ` ${ m.name } (${ m.frames })` ) );

		}

	}

	renderParams( overrides = {} ) {

		const form = $( 'param-form' );
		form.textContent = '';
		const defaults = this.presets[ $( 'animation-preset' ).value ];
		for ( const [ k, v ] of flatten( defaults ) ) {

			const input = typeof v === 'boolean'
				? el( 'input', { type: 'checkbox', checked: v, dataset: { param: k, kind: 'bool' } } )
				: el( 'input', { value: String( v ), size: 8, dataset: { param: k, kind: typeof v === 'number' ? 'number' : 'text' } } );
			input.addEventListener( 'input', () => input.classList.toggle( 'changed', JSON.stringify( this.valueOf( input ) ) !== JSON.stringify( v ) ) );
			form.append( el( 'label', { htmlFor: `p-${ k }` }, k ), input );
			input.id = `p-${ k }`;
			if ( k in overrides ) {

				if ( input.dataset.kind === 'bool' ) input.checked = !! overrides[ k ];
				else input.value = String( overrides[ k ] );
				input.classList.add( 'changed' );

			}

		}

	}

	valueOf( input ) {

		if ( input.dataset.kind === 'bool' ) return input.checked;
		if ( input.dataset.kind === 'number' && input.value.trim() !== '' && ! isNaN( Number( input.value ) ) ) return Number( input.value );
		return input.value;

	}

	async create() {

		const { editor } = this;
		const motionIds = [ ...$( 'animation-motions' ).querySelectorAll( 'input:checked' ) ].map( ( i ) => i.value );
		const preset = $( 'animation-preset' ).value;
		const values = Object.fromEntries( [ ...$( 'param-form' ).querySelectorAll( 'input' ) ].map( ( i ) => [ i.dataset.param, this.valueOf( i ) ] ) );
		try {

			const body = { name: $( 'animation-name' ).value, motion_ids: motionIds, preset, overrides: overridesOf( this.presets[ preset ], values ) };
			const anim = this.editing ? await editor.api.changeAnimation( this.editing.id, body ) : await editor.api.createAnimation( body );
			this.edit( null );
			await this.refresh();
			await this.build( anim );

		} catch ( err ) {

			editor.signals.message.dispatch( err.message, 'error' );

		}

	}

	renderList() {

		const list = $( 'animation-list' );
		list.textContent = '';
		for ( const a of this.editor.animations ) {

			list.append( el( 'li', { dataset: { id: a.id } },
				el( 'span', { className: 'grow' }, el( 'strong', {}, a.name ), ` · ${ a.motion_ids.length } · ${ a.preset } · ${ a.current_version_id ? t( 'built' ) : t( 'notBuilt' ) }` ),
				el( 'button', { type: 'button', className: 'settings', onclick: () => this.edit( a ) }, t( 'settings' ) ),
				el( 'button', { type: 'button', className: 'build', onclick: () => this.build( a ) }, t( 'build' ) ),
				el( 'button', { type: 'button', className: 'open', disabled: ! a.current_version_id, onclick: () => this.app.open( a.id ) }, t( 'open' ) ) ) );

		}

	}

	/** Show `anim`'s settings in the form (saved with PATCH), or with null an empty form for a new one. */
	edit( anim ) {

		this.editing = anim;
		$( 'animation-form-title' ).textContent = anim ? t( 'editing', anim.name ) : t( 'newAnimation' );
		$( 'animation-submit' ).textContent = anim ? t( 'saveBuild' ) : t( 'create' );
		$( 'animation-new' ).hidden = ! anim;
		$( 'animation-name' ).value = anim ? anim.name : '';
		const ids = new Set( anim ? anim.motion_ids : [] );
		for ( const box of $( 'animation-motions' ).querySelectorAll( 'input' ) ) box.checked = ids.has( box.value );
		$( 'animation-preset' ).value = anim ? anim.preset : 'default';
		this.renderParams( anim ? anim.overrides : {} );
		if ( anim ) $( 'param-details' ).open = Object.keys( anim.overrides ).length > 0;

	}

	async build( anim ) {

		const { editor } = this;
		try {

			const job = await editor.api.build( anim.id );
			const done = await this.follow( job, `${ t( 'build' ) }: ${ anim.name }` );
			await this.refresh();
			if ( done.status === 'succeeded' ) await this.app.open( anim.id );

		} catch ( err ) {

			editor.signals.message.dispatch( err.message, 'error' );

		}

	}

	/** Show a job's progress stage by stage until it ends; resolves to the final job. */
	async follow( job, title ) {

		const { editor } = this;
		$( 'job' ).hidden = false;
		$( 'job-title' ).textContent = title;
		const stages = $( 'job-stages' );
		stages.textContent = '';
		const seen = new Map();
		this.job = job;
		$( 'job-cancel' ).disabled = false;
		const final = await editor.api.followJob( job.id, ( j ) => {

			editor.signals.jobChanged.dispatch( j );
			$( 'job-progress' ).value = j.fraction;
			if ( j.stage ) {

				if ( ! seen.has( j.stage ) ) {

					for ( const li of seen.values() ) li.classList.remove( 'current' );
					const li = el( 'li', { className: 'current' } );
					seen.set( j.stage, li );
					stages.append( li );

				}

				seen.get( j.stage ).textContent = t( 'jobStage', j.stage, j.fraction );

			}

			$( 'job' ).dataset.status = j.status;

		} );
		this.job = null;
		$( 'job-cancel' ).disabled = true;
		if ( final.status === 'succeeded' ) editor.signals.message.dispatch( t( 'jobDone' ), 'info' );
		else editor.signals.message.dispatch( t( 'jobFailed', jobErrorText( final ) ), 'error' );
		return final;

	}

}

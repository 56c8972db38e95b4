// FigureFollow: keeps a wandering figure in view (the viewer's camera and the editor's preview).
//
// With floor alignment every transition (and every pass through a walking motion's loop)
// multiplies the player's placement matrix `world`, so the figure wanders over the floor. Each
// drawn frame, the figure's floor position (world applied to the shown skeleton's root joint) is
// followed by a critically damped spring, and the camera position and the orbit target move by
// the spring's step: the camera's offset from its target — the user's orbit, zoom and pan — is
// kept as it is, only carried along.
// `aim()` places the camera in front of the figure (the first frame, the viewer's "reset view").
//
// - Floor plane only (x and z; y is up): the alignment never moves the figure vertically, and
//   following the height would bob the camera at every squat, jump or arm raise.
// - The root joint (HipCenter), not the box centre of the cloud: a raised arm widens the box, and
//   a camera following the box centre would sway the torso across the screen at every repetition.
// - Critically damped, smoothing time SMOOTH_TIME = 0.3 s (omega = 2 / 0.3 s): no overshoot for a
//   figure moving one way (the spring's impulse response is positive), a steady lag of
//   speed x 0.3 s (0.4 m at a walking 1.4 m/s: a fifth of the half-width of a landscape view at
//   the viewer's 3.4 m, two fifths in portrait), and the step is the exact solution of the spring over `dt` for the frame's
//   goal, so 30, 60 or 120 Hz drawing follow the same path. A dropped frame (all-zero joints)
//   or a frame whose skeleton has not arrived holds the goal where it was.
// Nothing is allocated per frame.

export const SMOOTH_TIME = 0.3; // seconds
const SETTLED = 1e-5; // metres (and metres per second): closer than this the spring stops

export class FigureFollow {

	/** `pkg`: the player's ViewerPackage (`player.pkg`). */
	constructor( pkg, { smoothTime = SMOOTH_TIME } = {} ) {

		this.pkg = pkg;
		this.smoothTime = smoothTime; // seconds; the spring's omega is 2 / smoothTime
		const names = pkg.manifest.joint_names || [];
		this.root = Math.max( 0, names.indexOf( 'HipCenter' ) ); // joint 0 is the root in every layout
		this.placed = false;
		// the figure's floor position this frame (goal) and the spring (position, velocity), metres
		this.goalX = 0;
		this.goalZ = 0;
		this.x = 0;
		this.z = 0;
		this.vx = 0;
		this.vz = 0;
		this.moved = 0; // metres the camera has been carried in total (tests, kiosks)

	}

	/** Measure the goal from the player's shown skeleton (`jointRef`) and placement `world` (column-major 4x4); false when nothing to measure. */
	measure( jointRef, world ) {

		const b = jointRef.block >= 0 ? this.pkg.blocks[ jointRef.block ] : null;
		if ( ! b ) return false;
		const k = ( jointRef.local * this.pkg.jointCount + this.root ) * 3;
		const j = b.joints;
		const x = j[ k ], y = j[ k + 1 ], z = j[ k + 2 ];
		if ( x === 0 && y === 0 && z === 0 ) return false; // a frame the sensor dropped
		this.goalX = world[ 0 ] * x + world[ 4 ] * y + world[ 8 ] * z + world[ 12 ];
		this.goalZ = world[ 2 ] * x + world[ 6 ] * y + world[ 10 ] * z + world[ 14 ];
		return true;

	}

	/**
	 * Place `view`'s camera in front of the figure as it is now — on the sensor's side (the
	 * sensor is at the origin, the figure at +z), 3.4 m back and 0.25 m up, looking at the centre
	 * of the shown frame, which goes into `target` (a Vector3: the orbit target) — and put the
	 * spring on the figure.
	 */
	aim( view, player, target ) {

		view.frameCentre( player.cloudRef, player.jointRef, target );
		view.camera.position.set( target.x, target.y + 0.25, target.z - 3.4 );
		view.camera.lookAt( target );
		this.place( player.jointRef, player.world );

	}

	/** Put the spring on the figure, at rest (the camera has just been placed in front of it). */
	place( jointRef, world ) {

		if ( ! this.measure( jointRef, world ) ) return false;
		this.x = this.goalX;
		this.z = this.goalZ;
		this.vx = this.vz = 0;
		this.placed = true;
		return true;

	}

	/**
	 * Follow the figure for `dt` seconds: move `position` and `target` (objects with x and z,
	 * e.g. the camera's position and OrbitControls' target; either may be null) by the spring's
	 * step. Returns true when they moved (the frame needs drawing again).
	 */
	update( jointRef, world, dt, position, target ) {

		if ( ! this.placed ) {

			this.place( jointRef, world ); // the camera was placed in front of the figure as it is
			return false;

		}

		this.measure( jointRef, world ); // else the goal stays where it was
		const ex = this.x - this.goalX;
		const ez = this.z - this.goalZ;
		if ( Math.abs( ex ) < SETTLED && Math.abs( ez ) < SETTLED && Math.abs( this.vx ) < SETTLED && Math.abs( this.vz ) < SETTLED ) {

			this.vx = this.vz = 0;
			return false;

		}

		// exact step of e'' + 2w e' + w^2 e = 0 (e = spring - goal) over dt
		const w = 2 / this.smoothTime;
		const decay = Math.exp( - w * dt );
		const jx = ( this.vx + w * ex ) * dt;
		const jz = ( this.vz + w * ez ) * dt;
		const nx = this.goalX + ( ex + jx ) * decay;
		const nz = this.goalZ + ( ez + jz ) * decay;
		this.vx = ( this.vx - w * jx ) * decay;
		this.vz = ( this.vz - w * jz ) * decay;
		const dx = nx - this.x;
		const dz = nz - this.z;
		this.x = nx;
		this.z = nz;
		if ( position ) {

			position.x += dx;
			position.z += dz;

		}

		if ( target ) {

			target.x += dx;
			target.z += dz;

		}

		this.moved += Math.sqrt( dx * dx + dz * dz );
		return true;

	}

}

/**
 * Where the figure is on screen (tests and kiosks; allocates): the centre of the shown frame
 * (CloudView.frameCentre, world applied) and its normalised device coordinates in `view.camera`.
 */
export function figureOnScreen( view, player ) {

	const c = view.frameCentre( player.cloudRef, player.jointRef, view.camera.position.clone() );
	const centre = [ c.x, c.y, c.z ];
	view.camera.updateMatrixWorld();
	c.project( view.camera );
	const p = view.camera.position;
	return { centre, ndc: [ c.x, c.y, c.z ], camera: [ p.x, p.y, p.z ] };

}

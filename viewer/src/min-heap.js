// A binary min-heap for the playback model's route search (playback-model.js).

// a binary min-heap of (key, value) pairs, ties broken by the smaller value (as Python's heapq of tuples)
export class MinHeap {

	constructor() {

		this.keys = [];
		this.values = [];

	}

	get size() {

		return this.keys.length;

	}

	get topKey() {

		return this.keys[ 0 ];

	}

	_less( i, j ) {

		return this.keys[ i ] < this.keys[ j ] || ( this.keys[ i ] === this.keys[ j ] && this.values[ i ] < this.values[ j ] );

	}

	_swap( i, j ) {

		const k = this.keys[ i ];
		const v = this.values[ i ];
		this.keys[ i ] = this.keys[ j ];
		this.values[ i ] = this.values[ j ];
		this.keys[ j ] = k;
		this.values[ j ] = v;

	}

	push( key, value ) {

		let i = this.keys.length;
		this.keys.push( key );
		this.values.push( value );
		while ( i > 0 ) {

			const parent = ( i - 1 ) >> 1;
			if ( ! this._less( i, parent ) ) break;
			this._swap( i, parent );
			i = parent;

		}

	}

	pop() {

		const top = this.values[ 0 ];
		const lastKey = this.keys.pop();
		const lastValue = this.values.pop();
		if ( this.keys.length > 0 ) {

			this.keys[ 0 ] = lastKey;
			this.values[ 0 ] = lastValue;
			let i = 0;
			for ( ;; ) {

				const l = 2 * i + 1;
				const r = l + 1;
				let m = i;
				if ( l < this.keys.length && this._less( l, m ) ) m = l;
				if ( r < this.keys.length && this._less( r, m ) ) m = r;
				if ( m === i ) break;
				this._swap( i, m );
				i = m;

			}

		}

		return top;

	}

}

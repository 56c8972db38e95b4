"""The viewer package: what the tablet downloads to play a published motion graph.

A package is a ``manifest.json`` and a few binary blocks (``b000.bin`` ...), see
``backend/docs/viewer-package.md``. It holds only the frames the player can show — each motion's
range lo..hi of the playback model (``kinegraph.motion.graph.playback``: the loop, the frames a
transition lands on before it, those a player plays through after it toward an exit) — and the
spliced frames of each junction. Cloud positions are quantised to 8 (or 16) bit integers inside
each frame's bounding box, so the GPU dequantises them with one pair of uniforms per frame.

The package is pure: numpy in, bytes out. It imports no web, database or job code.

=============  ====================================================================================
module         what it holds
=============  ====================================================================================
``format``     the format's names (``FORMAT``, ``MANIFEST``) and the encoder's knobs (``PackageParams``)
``encoder``    which frames and junctions go in, in which order, and the manifest (``encode_package``)
``blocks``     one block's layout: its sections (boxes, offsets, joints, positions, colours)
``codec``      quantisation, Morton order and varints of positions; colour palettes and runs
``kernels``    the codec's numba kernels (a block's frames coded at once, the radix sort)
``decoder``    the package read back, for tests and tools (``decode_package``)
=============  ====================================================================================

Symbols: F frames of a motion, J joints, P points, n splice half-width, b position bits.
"""

from __future__ import annotations

from kinegraph.motion.io.viewer_package.decoder import decode_package
from kinegraph.motion.io.viewer_package.encoder import SpliceFrames, encode_graph, encode_package
from kinegraph.motion.io.viewer_package.format import FORMAT, MANIFEST, PackageParams

__all__ = ["FORMAT", "MANIFEST", "PackageParams", "SpliceFrames", "decode_package", "encode_graph", "encode_package"]

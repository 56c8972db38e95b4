"""The viewer package's format names and the encoder's knobs (``backend/docs/viewer-package.md``)."""

from __future__ import annotations

from dataclasses import dataclass

FORMAT = "kinegraph.viewer/2"
#: formats the decoder reads (the blocks are the same; /1 manifests predate the /2 playback model)
FORMATS = ("kinegraph.viewer/1", FORMAT)
MANIFEST = "manifest.json"
#: every section of a block starts at a multiple of this many bytes
ALIGN = 4


@dataclass(frozen=True)
class PackageParams:
    """Knobs of the viewer-package encoder."""

    position_bits: int = 8  # bits per quantised coordinate (8 or 16); 8 keeps paper-4 under 25 MB
    morton_varint: bool = True  # 8-bit only: store each frame's points sorted by Morton code as varint gaps (about 2 bytes a point instead of 3)
    frames_per_block: int = 30  # frames per binary block, so the first frame arrives early
    first_block_frames: int = 8  # frames in the package's very first block (the first frame shows once it is in)
    include_colors: bool = True  # keep per-point colours when the capture has them
    color_palette: bool = True  # colours as a per-block palette (at most 256) and one index byte a point: exact up to 256 colours, else clustered
    max_points_per_frame: int = 65_536  # frames with more points are thinned evenly to this

    def __post_init__(self) -> None:
        if self.position_bits not in (8, 16):
            raise ValueError(f"position_bits must be 8 or 16, got {self.position_bits}")
        if self.frames_per_block < 1 or self.first_block_frames < 1:
            raise ValueError(f"frames_per_block and first_block_frames must be at least 1, got {self.frames_per_block}, {self.first_block_frames}")
        if self.max_points_per_frame < 1:
            raise ValueError(f"max_points_per_frame must be at least 1, got {self.max_points_per_frame}")


"""The motion-graph method (docs/method.md): DistMotion (``distance``, with its input checks
``distance_inputs``, numba kernels ``distance_kernels``, numpy reference ``distance_reference`` and
local minima ``distance_minima``; floor-aligned: ``align``, its kernels ``align_kernels``), the
activity of a take (``activity``), self-loops (``loops``), transitions and skips (``transitions``),
bridges and shortcuts (``bridges``), splices (``splice``), the playback model (``playback``) and
what is measured on it (``quality``, ``health``), and the checks of hand edits (``edit_checks``)."""

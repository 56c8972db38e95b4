"""The motion-graph method (docs/method.md): DistMotion (``distance``, with its input checks
``distance_inputs``, numba kernels ``distance_kernels``, numpy reference ``distance_reference`` and
local minima ``distance_minima``; floor-aligned: ``align``, its kernels ``align_kernels``), the
activity of a take (``activity``), self-loops (``loops``), transitions (``transitions``, the candidates each pair keeps ``transition_select``) and skips
(``skips``), bridges and shortcuts (``bridges``), splices (``splice``), the playback model
(``playback``, its compiled route search ``routes`` and a frame-by-frame ``player``) and what is
measured on it (``quality``, ``health``), and the checks of hand edits (``edit_checks``)."""

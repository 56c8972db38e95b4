"""Fixtures shared by the motion tests of several folders (helpers live in ``kgtest.py`` and
``tests/backend/support/``)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def paper4_prepared():
    """The paper-4 workload (300 frames, 3,000 points a frame) as the pipeline prepares it for a
    build at 30 fps: the input of the faster kernels' tests (clouds/test_fast_kernels.py and
    io/viewer_package/test_viewer_package_kernels.py), built once for both."""
    from kinegraph.motion.pipeline import _prepare
    from kinegraph.motion.synth.workloads import paper4

    return _prepare(paper4(frames=300, points_per_frame=3000, cache=False), 30.0)

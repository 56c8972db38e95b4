"""The agent's own environment (``make agent``: capture-agent/.venv, MediaPipe with numpy<2), for
tests that run the agent there as a subprocess. ``KINEGRAPH_AGENT_PYTHON`` names another python."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def agent_python() -> Path:
    return Path(os.environ.get("KINEGRAPH_AGENT_PYTHON") or REPO / "capture-agent" / ".venv" / "bin" / "python")


@pytest.fixture(scope="session")
def agent_py() -> Path:
    """The agent environment's python, with MediaPipe importable (skip, or fail under CI, when not)."""
    py = agent_python()
    why = None
    if not py.is_file():
        why = f"{py} is missing: run 'make agent'"
    else:
        r = subprocess.run([str(py), "-c", "from kinegraph_capture.trackers import mediapipe_available as m; "
                            "from kinegraph_capture.photo import find_photo as f; assert m(), 'MediaPipe'; "
                            "assert f(), 'photograph'"], capture_output=True, text=True, timeout=120)
        if r.returncode != 0:
            why = f"the agent environment {py} lacks MediaPipe or the test photograph (run 'make agent'): {r.stderr[-400:]}"
    if why:
        if os.environ.get("CI") == "true":
            pytest.fail(why)
        pytest.skip(why)
    return py

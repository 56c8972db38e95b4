"""Helpers shared by test modules (import as ``from kgtest import dataset_path``); the synthetic body
of the cloud tests is ``tests/backend/support/bodies.py``.

Real recordings live in ``../shared/datasets`` beside the checkout (never in the repo). Tests that
need them skip locally when the folder is missing, but fail loudly under CI (``CI=true``).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATASETS = Path(os.environ.get("KINEGRAPH_DATASETS", REPO.parent / "shared" / "datasets"))


def dataset_path(*parts: str) -> Path:
    """Path of a file under the shared datasets; skip (or fail under CI) when it is missing."""
    p = DATASETS.joinpath(*parts)
    if not p.exists():
        msg = f"real recording {p} is missing (expected ../shared/datasets beside the checkout)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    return p

"""Parameter presets of the motion-graph build, for the editor's parameter form and scripts."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from kinegraph.api.auth import Reader

router = APIRouter(prefix="/presets", tags=["animations"])

@router.get("")
def list_presets(_: Reader) -> dict[str, Any]:
    """Every preset's full parameters (nested, as graph.json ``params``); override them by dotted name."""
    from kinegraph.motion.params import PRESETS, params_to_dict, preset

    return {"presets": {name: params_to_dict(preset(name)) for name in sorted(PRESETS)}}

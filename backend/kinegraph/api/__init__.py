"""The REST API under ``/api/v1``: one router per resource."""

from fastapi import APIRouter

from kinegraph.api import (agents, animations, capture_preview, captures, exports, heatmaps, jobs, motions, presets, public,
                           shares, tokens)

api_router = APIRouter(prefix="/api/v1")
for _module in (tokens, motions, captures, capture_preview, agents, animations, exports, heatmaps, presets, jobs, shares, public):
    api_router.include_router(_module.router)

__all__ = ["api_router"]

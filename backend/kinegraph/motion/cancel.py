"""Cancellation, one way through the whole core.

Every long step of the core (the build, hand edits, the transition search, bridges, cloud
deformation) takes an optional ``cancel`` callable and polls it between units of work. When it
returns True the step raises :class:`Cancelled` and returns nothing: no partial result is ever
handed back as if it were whole. Callers (the job functions) catch this one exception.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["Cancel", "Cancelled", "check"]

#: polled between units of work; True asks the core to stop
Cancel = Callable[[], bool]


class Cancelled(Exception):
    """The caller's ``cancel()`` returned True; the step stopped and stored nothing."""


def check(cancel: Cancel | None, where: str) -> None:
    """Raise :class:`Cancelled` (naming ``where``) when ``cancel`` is given and returns True."""
    if cancel is not None and cancel():
        raise Cancelled(f"cancelled during {where}")

"""The decoding budget: how much memory reading one file may take, checked before decoding.

Every reader works out, from headers alone, how many bytes its decoded arrays and working
copies will take (npz: the ``.npy`` member headers; depth PNGs: each IHDR; BVH: channels x
frames and joints x frames; zips: the entries' declared sizes) and calls ``check`` before it
inflates or allocates anything. Over the budget the file is refused with ``BudgetError``, a
``ReaderError`` whose ``status`` is 413, so the API answers 413 naming the file, what it would
take and the limit.

The budget is a context variable: the server sets it per request from the setting
``max_decode_bytes`` (``with decode_budget(n): ...``); the command line and library calls get
``DEFAULT_BYTES``. A context variable keeps the readers' signatures as they are and follows a
request into its worker thread (``run_in_threadpool`` copies the context).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from contextvars import ContextVar

from kinegraph.motion.io.errors import ReaderError

#: Budget outside the server (CLI, scripts): 4 GiB, the design's memory target of a build.
DEFAULT_BYTES = 4 * 1024**3

_budget: ContextVar[int] = ContextVar("kinegraph_decode_budget", default=DEFAULT_BYTES)


class BudgetError(ReaderError):
    """A file whose decoded form would take more memory than the budget (HTTP 413)."""

    status = 413


def limit() -> int:
    """The budget in bytes of the current context."""
    return _budget.get()


@contextlib.contextmanager
def decode_budget(nbytes: int) -> Iterator[None]:
    """Within the block, readers refuse files whose decoded form exceeds ``nbytes``."""
    if nbytes <= 0:
        raise ValueError(f"a decode budget must be positive, got {nbytes}")
    token = _budget.set(int(nbytes))
    try:
        yield
    finally:
        _budget.reset(token)


def mib(n: int) -> str:
    return f"{n / 1024**2:,.1f} MiB"


def check(source: str, what: str, nbytes: int) -> None:
    """Raise ``BudgetError`` when decoding ``what`` of ``source`` would take more than the budget.

    ``what`` says what the estimate is of ("12 PNG frames of 8000x8000 16-bit pixels").
    """
    cap = limit()
    if nbytes > cap:
        raise BudgetError(source, f"{what} would take {mib(nbytes)} of memory to decode, more than the limit of "
                                  f"{mib(cap)} (KINEGRAPH_MAX_DECODE_BYTES); split the file or send fewer frames")

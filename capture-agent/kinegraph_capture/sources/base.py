"""The interface every source implements: open, read frames with a timeout, close; and how a
frame is handed on to the thread that reads it (``offer``)."""

from __future__ import annotations

import abc
import queue
import threading
from typing import Any

from ..frames import DeviceInfo, Frame


class SourceError(RuntimeError):
    """A source cannot be opened or read; the message says what to check."""


class EndOfStream(Exception):
    """A finite source (a recording) has delivered its last frame."""


class Source(abc.ABC):
    """A depth camera or something that behaves like one.

    Use as a context manager or call :meth:`open` / :meth:`close`. :meth:`read` never blocks
    longer than its timeout.
    """

    _info: DeviceInfo | None = None

    @abc.abstractmethod
    def open(self) -> DeviceInfo:
        """Open the source and return its description."""

    @abc.abstractmethod
    def read(self, timeout_s: float = 1.0) -> Frame | None:
        """Next frame, or None when none arrived within ``timeout_s``.

        Raises
        ------
        EndOfStream
            After the last frame of a finite source.
        """

    @abc.abstractmethod
    def close(self) -> None:
        """Release the device; safe to call twice."""

    @property
    def info(self) -> DeviceInfo:
        if self._info is None:
            raise SourceError(f"{type(self).__name__} is not open; call open() first")
        return self._info

    def __enter__(self) -> "Source":
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def offer(q: queue.Queue, item: Any, stop: threading.Event, lossless: bool) -> bool:
    """Hand ``item`` on through ``q``; True when it was dropped.

    Lossless: wait for room (in 0.2 s steps) until it is taken or ``stop`` is set, never dropping
    it. Otherwise only when there is room now: a reader that is behind loses the item.
    """
    if lossless:
        while not stop.is_set():
            try:
                q.put(item, timeout=0.2)
                return False
            except queue.Full:
                continue
        return False
    try:
        q.put_nowait(item)
    except queue.Full:
        return True
    return False

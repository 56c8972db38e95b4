"""How a source or the recorder hands a frame on (``sources.base.offer``): lossless waits, lossy drops."""

from __future__ import annotations

import queue
import threading

from kinegraph_capture.sources.base import offer


def test_lossy_offer_drops_when_the_reader_is_behind():
    q: queue.Queue = queue.Queue(maxsize=1)
    stop = threading.Event()
    assert offer(q, 1, stop, lossless=False) is False
    assert offer(q, 2, stop, lossless=False) is True  # full: dropped
    assert q.get_nowait() == 1 and q.empty()


def test_lossless_offer_waits_for_room_and_gives_up_only_when_stopped():
    q: queue.Queue = queue.Queue(maxsize=1)
    stop = threading.Event()
    q.put(0)
    threading.Timer(0.3, q.get).start()  # the reader catches up
    assert offer(q, 1, stop, lossless=True) is False
    assert q.get_nowait() == 1
    q.put(0)
    threading.Timer(0.3, stop.set).start()  # stopped while full: not put, not counted as a drop
    assert offer(q, 2, stop, lossless=True) is False
    assert q.get_nowait() == 0 and q.empty()

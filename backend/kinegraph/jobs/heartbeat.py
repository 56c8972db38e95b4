"""Workers say they are alive: a Redis key per worker process, renewed every few seconds, expiring
on its own when the worker stops or is killed. /readyz and /metrics read them (``seen_workers``).

The key holds the worker's name (``host:pid:random``), its host and pid, and when it last beat;
never a URL or a secret.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import threading
import time
from typing import Any

log = logging.getLogger(__name__)

KEY_PREFIX = "kinegraph:worker:"
#: the Redis list Celery's Redis transport keeps the queue's waiting messages in (celery_app's queue name)
QUEUE_KEY = "kinegraph"


def redis_client(url: str) -> Any:
    import redis

    return redis.Redis.from_url(url, socket_timeout=2, socket_connect_timeout=2)


def beat(r: Any, worker: str, ttl_s: float, **info: Any) -> None:
    doc = {"name": worker, "host": socket.gethostname(), "pid": os.getpid(), "seen": time.time(), **info}
    r.set(KEY_PREFIX + worker, json.dumps(doc), ex=max(1, int(round(ttl_s))))


def seen_workers(r: Any) -> list[dict[str, Any]]:
    """The workers whose key has not expired, each with ``age_s`` since its last beat."""
    now, out = time.time(), []
    for key in r.scan_iter(match=KEY_PREFIX + "*", count=200):
        raw = r.get(key)
        if raw is None:
            continue
        try:
            doc = json.loads(raw)
        except ValueError:
            continue
        doc["age_s"] = round(max(0.0, now - float(doc.get("seen", 0))), 1)
        out.append(doc)
    return sorted(out, key=lambda d: d["age_s"])


def start_heartbeat(redis_url: str, worker: str, seen_s: float, stop: threading.Event) -> threading.Thread:
    """A daemon thread beating every ``seen_s / 4`` (at least 1 s) until ``stop``; the key lives ``seen_s``."""
    period = max(1.0, seen_s / 4)

    def run() -> None:
        r = redis_client(redis_url)
        while True:
            try:
                beat(r, worker, seen_s)
            except Exception as exc:  # noqa: BLE001 - the broker may be away for a moment; never log its URL
                log.warning("worker heartbeat failed (%s); retrying", type(exc).__name__)
            if stop.wait(period):
                break
        try:
            r.delete(KEY_PREFIX + worker)  # a clean stop is not "seen" any more
        except Exception:  # noqa: BLE001
            pass

    t = threading.Thread(target=run, name="kinegraph-heartbeat", daemon=True)
    t.start()
    return t

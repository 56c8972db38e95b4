"""The embedded runner: a dispatcher thread that claims queued jobs from the table and runs
them in a process pool, so numpy work never blocks the API.

At start-up and every few seconds the dispatcher re-queues jobs whose worker died (lease
lapsed, or a dead process of this host) — so a job left "running" by a killed server runs
again after the restart. ``InlineRunner`` runs a job in the caller's thread (tests, scripts).

The pool's processes die with the server, however it ends (``kill -9`` included): on Linux the
kernel sends them SIGKILL when it goes (``prctl(PR_SET_PDEATHSIG)``), elsewhere a watchdog
thread in each worker notices that its parent changed. Without that, a worker of a killed server
ran its job to the end and committed it with no server left; now the job's lease lapses, or the
restarted server sees the dead worker, and the job runs again from the start.
"""

from __future__ import annotations

import ctypes
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from sqlalchemy import select

from kinegraph.db.models import Job
from kinegraph.jobs.context import JobContext
from kinegraph.jobs.functions import run_job
from kinegraph.jobs.rows import recover_stale
from kinegraph.jobs.status import JobStatus
from kinegraph.settings import Settings

log = logging.getLogger(__name__)

_CTX: JobContext | None = None


def settings_payload(settings: Settings) -> dict[str, Any]:
    """Settings as plain values for a child process (the admin secret is not passed on)."""
    d = settings.model_dump(mode="json", exclude={"admin_token", "metrics_token"})
    d["start_runner"] = False
    d["migrate_on_start"] = False
    return d


#: prctl option: the signal this process gets when its parent ends (linux/prctl.h)
PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int, poll_seconds: float = 1.0) -> str:
    """End this process when ``parent_pid`` (its parent, the server) ends; returns the means used.

    On Linux the kernel sends SIGKILL at the parent's death (``PR_SET_PDEATHSIG``; strictly, at the
    end of the parent thread that started this process: the runner's dispatcher thread, which lives
    as long as the pool). Elsewhere, or if prctl fails, a daemon thread polls ``os.getppid()``. A
    parent that died before either was set up is caught by the check that follows.
    """
    how = "watchdog"
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0:
                how = "pdeathsig"
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:
        os._exit(1)  # orphaned already
    if how == "watchdog":
        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(poll_seconds)
            os._exit(1)

        threading.Thread(target=watch, name="kinegraph-parent-watchdog", daemon=True).start()
    return how


def _init_child(payload: dict[str, Any], parent_pid: int | None = None) -> None:
    global _CTX
    if parent_pid is not None:
        die_with_parent(parent_pid)
    settings = Settings(**payload)
    from kinegraph import logs

    logs.configure(settings.log_format)  # JSON logs: the job lines of the pool's processes too
    _CTX = JobContext.from_settings(settings)


def _run_in_child(job_id: str) -> str:
    assert _CTX is not None
    return run_job(_CTX, job_id)


class InlineRunner:
    """Runs each submitted job at once in the calling thread (tests can run jobs inline)."""

    def __init__(self, ctx: JobContext) -> None:
        self.ctx = ctx

    def start(self) -> None:
        recover_stale(self.ctx.session_factory, self.ctx.settings.job_max_attempts)

    def submit(self, job_id: str) -> None:
        while run_job(self.ctx, job_id) == JobStatus.queued.value:
            continue

    def health(self) -> dict:
        return {"queue": {"ok": True, "kind": "inline", "depth": 0}, "workers": {"ok": True, "kind": "inline", "count": 1}}

    def stop(self) -> None:
        pass


class InProcessRunner:
    """Dispatcher thread + process pool of ``settings.job_workers`` processes."""

    poll_seconds = 1.0

    def __init__(self, ctx: JobContext) -> None:
        self.ctx = ctx
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._inflight: dict[str, Future] = {}
        self._pool: ProcessPoolExecutor | None = None
        self._thread: threading.Thread | None = None
        self._last_pass = 0.0

    def start(self) -> None:
        recover_stale(self.ctx.session_factory, self.ctx.settings.job_max_attempts)
        self._pool = self._new_pool()
        self._thread = threading.Thread(target=self._loop, name="kinegraph-dispatcher", daemon=True)
        self._thread.start()

    def _new_pool(self) -> ProcessPoolExecutor:
        mp = multiprocessing.get_context("spawn")  # no fork of a threaded server
        return ProcessPoolExecutor(self.ctx.settings.job_workers, mp_context=mp, initializer=_init_child,
                                   initargs=(settings_payload(self.ctx.settings), os.getpid()))

    def health(self) -> dict:
        """The dispatcher thread is alive and passed recently; the process pool is up."""
        alive = self._thread is not None and self._thread.is_alive() and self._pool is not None
        age = round(time.monotonic() - self._last_pass, 1) if self._last_pass else None
        ok = alive and age is not None and age <= max(10.0, 10 * self.poll_seconds)
        return {"queue": {"ok": alive, "kind": "inprocess", "depth": None},
                "workers": {"ok": ok, "kind": "inprocess", "count": self.ctx.settings.job_workers,
                            "running": len(self._inflight), "dispatcher_age_s": age}}

    def submit(self, job_id: str) -> None:
        """A job row was queued: wake the dispatcher (the row itself is the queue)."""
        self._wake.set()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        if self._pool is not None:
            procs = list((getattr(self._pool, "_processes", None) or {}).values())
            self._pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:  # running jobs are re-queued at the next start (their lease lapses)
                p.terminate()
            for p in procs:
                p.join(timeout=5)

    def _loop(self) -> None:
        last_recover = 0.0
        while not self._stop.is_set():
            try:
                now = time.monotonic()
                if now - last_recover > max(1.0, self.ctx.settings.job_lease_seconds / 3):
                    recover_stale(self.ctx.session_factory, self.ctx.settings.job_max_attempts)
                    last_recover = now
                self._dispatch()
                self._last_pass = time.monotonic()
            except Exception:
                log.exception("job dispatcher pass failed; retrying")
            self._wake.wait(self.poll_seconds)
            self._wake.clear()

    def _dispatch(self) -> None:
        broken = False
        for jid, fut in list(self._inflight.items()):
            if fut.done():
                del self._inflight[jid]
                if fut.exception() is not None:
                    broken |= isinstance(fut.exception(), BrokenProcessPool)
                    log.error("job %s crashed its worker process: %r", jid, fut.exception())
        if broken:  # a worker process died (killed, out of memory): its job is re-queued by its lease
            old, self._pool = self._pool, self._new_pool()
            old.shutdown(wait=False, cancel_futures=True)
            for jid in list(self._inflight):
                self._inflight.pop(jid)
            recover_stale(self.ctx.session_factory, self.ctx.settings.job_max_attempts)
        free = self.ctx.settings.job_workers - len(self._inflight)
        if free <= 0 or self._pool is None:
            return
        with self.ctx.session_factory() as s:
            ids = s.scalars(select(Job.id).where(Job.status == JobStatus.queued.value)
                            .order_by(Job.created_at).limit(free + len(self._inflight))).all()
        for jid in ids:
            if jid in self._inflight or free <= 0:
                continue
            fut = self._pool.submit(_run_in_child, jid)
            fut.add_done_callback(lambda _f: self._wake.set())
            self._inflight[jid] = fut
            free -= 1

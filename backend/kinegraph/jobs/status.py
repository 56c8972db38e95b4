"""Job states and the exceptions a job function raises to end in one of them."""

from __future__ import annotations

from enum import Enum


class JobStatus(str, Enum):
    """Where a job is: queued -> running -> succeeded | failed | cancelled."""

    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"

    @property
    def terminal(self) -> bool:
        return self in (JobStatus.succeeded, JobStatus.failed, JobStatus.cancelled)


TERMINAL = frozenset(s.value for s in JobStatus if s.terminal)


class JobCancelled(Exception):
    """The job was asked to stop; it ends ``cancelled`` and stores nothing."""


class JobFailed(Exception):
    """The job cannot succeed (bad input, missing motion); it ends ``failed`` with this message.

    ``JobFailed.coded(code, **params)`` gives the message as a code of ``kinegraph.messages`` too,
    which the job row keeps beside the English (``error_code``, ``error_params``).
    """

    def __init__(self, message: str = "", *, code: str | None = None, params: dict | None = None) -> None:
        super().__init__(message)
        self.code, self.params = code, params

    @classmethod
    def coded(cls, code: str, **params) -> "JobFailed":
        from kinegraph.messages import text

        return cls(text(code, **params), code=code, params=params)


class RetryJob(Exception):
    """A passing problem (database busy, lost lease); the job is queued again while attempts remain."""


class LeaseLost(RetryJob):
    """Another worker took the job over after this one's lease lapsed; this worker stores nothing."""

"""``kinegraph worker``: a Celery worker running build jobs from the Redis queue.

Use with ``KINEGRAPH_JOB_RUNNER=celery`` on the API and the same ``KINEGRAPH_DATABASE_URL``,
``KINEGRAPH_REDIS_URL`` and blob store everywhere: a bucket (``KINEGRAPH_BLOB_URL=s3://...``) on
several hosts, or one blob folder (``KINEGRAPH_BLOB_DIR``) the workers share on one machine.
"""

from __future__ import annotations

import argparse

HELP = "run a Celery worker for build jobs (scale-out deployment)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--concurrency", type=int, default=1, help="jobs run at once (processes; default 1)")
    p.add_argument("--pool", choices=["prefork", "solo", "threads"], default="prefork",
                   help="Celery pool (solo: run jobs in the worker process itself)")
    p.add_argument("--loglevel", default="info", help="Celery log level (default info)")


def run(args: argparse.Namespace) -> int:
    from kinegraph import logs
    from kinegraph.db.session import migrate
    from kinegraph.jobs.celery_app import celery, context

    logs.configure(context().settings.log_format)  # JSON lines with the job id, as on the API
    migrate(context().settings.database_url)
    celery.worker_main(["worker", "-Q", "kinegraph", f"--concurrency={args.concurrency}", f"--pool={args.pool}",
                        f"--loglevel={args.loglevel}", "--without-gossip", "--without-mingle", "--without-heartbeat"])
    return 0

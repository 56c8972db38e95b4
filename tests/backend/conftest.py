"""Fixtures of the backend tests: an app on SQLite and on the machine's PostgreSQL, jobs run inline.

Helpers shared by the backend tests (factories, the S3 server, small recordings, the synthetic body
of the cloud tests) are in ``tests/backend/support/`` (on the path by tests/pytest.ini)."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from factories import make_settings, pg_schema


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def db_url(request, tmp_path):
    """A fresh database: a SQLite file, or a new schema on 127.0.0.1:5432 (dropped afterwards)."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'kinegraph.db'}"
    else:
        with pg_schema() as url:
            yield url


@pytest.fixture
def settings(tmp_path, db_url):
    return make_settings(tmp_path, db_url)


@pytest.fixture
def client(settings):
    """A TestClient of the app with jobs run inline (inside the request that starts them)."""
    from kinegraph.app import create_app

    with TestClient(create_app(settings, runner="inline")) as c:
        yield c


@pytest.fixture
def sqlite_client(tmp_path):
    """A client on SQLite only (for tests that need no second database)."""
    from kinegraph.app import create_app

    with TestClient(create_app(make_settings(tmp_path), runner="inline")) as c:
        yield c

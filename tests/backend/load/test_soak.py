"""``kinegraph bench soak`` in a short run (issue 13): 0 5xx, every malformed request a 4xx, no stuck
jobs, no leftover files, the server alive. Memory growth is printed, not asserted, at this length
(a 15 s run has not levelled off; the 5-minute run's figure is the one held to RSS_BOUND_MB)."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow


def test_short_soak_has_no_5xx_no_stuck_jobs_and_leaves_nothing():
    from kinegraph.bench.soak import measure

    # at least 6 requests a client however busy the machine is (a run's size by count, not by speed)
    f = measure(seconds=15.0, clients=20, min_requests_each=6)
    print(f)
    assert f["server_alive"]
    assert f["requests"] >= 120, f
    assert f["5xx"] == 0, f["first_5xx"]
    assert f["malformed"] > 0 and f["malformed_4xx"] == f["malformed"], f
    assert f["failures"] == 0, f["first_failures"]
    assert f["stuck_jobs"] == 0
    assert f["leftover_files"] == 0, f["first_leftovers"]
    assert f["rss_end_MB"] > 0 and f["rss_warm_MB"] > 0  # the server's memory was sampled


def test_leftover_accounting_finds_unreferenced_files(tmp_path):
    import sqlite3

    from kinegraph.bench.soak import _leftovers

    data, tmp = tmp_path / "data", tmp_path / "tmp"
    (data / "blobs" / "captures" / "c1").mkdir(parents=True)
    (data / "blobs" / "motions").mkdir()
    (data / "blobs" / "versions" / "v1").mkdir(parents=True)
    tmp.mkdir()
    with sqlite3.connect(data / "kinegraph.db") as db:
        db.execute("CREATE TABLE motions (blob_key TEXT)")
        db.execute("CREATE TABLE capture_chunks (blob_key TEXT)")
        db.execute("CREATE TABLE graph_versions (id TEXT)")
        db.execute("INSERT INTO motions VALUES ('motions/a.npz')")
        db.execute("INSERT INTO graph_versions VALUES ('v1')")
    for rel in ("motions/a.npz", "versions/v1/graph.json"):
        (data / "blobs" / rel).write_bytes(b"x")
    assert _leftovers(data, tmp) == []
    (data / "blobs" / "motions" / "b.npz").write_bytes(b"x")
    (data / "blobs" / "captures" / "c1" / ".tmp-123").write_bytes(b"x")
    (data / "blobs" / "captures" / "c1" / "0000000-ab.npz").write_bytes(b"x")
    (tmp / "spool").write_bytes(b"x")
    assert sorted(_leftovers(data, tmp)) == ["TMPDIR/spool", "captures/c1/.tmp-123", "captures/c1/0000000-ab.npz",
                                             "motions/b.npz"]

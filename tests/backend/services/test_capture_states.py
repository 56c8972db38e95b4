"""``services.captures``: the gaps still to upload, and a capture's state moves only from the state
its caller saw (two finishes racing never both win)."""

from __future__ import annotations

from factories import open_capture
from kinegraph.db.models import Capture
from kinegraph.services.captures import gaps, move_capture


def test_gaps_are_ranges_of_the_missing_numbers():
    assert gaps([], 3) == [(0, 2)]
    assert gaps([0, 1, 2], 3) == []
    assert gaps([1, 4, 5, 9], 8) == [(0, 0), (2, 3), (6, 7)]
    assert gaps([9_999], 10_000) == [(0, 9_998)]


def test_a_capture_moves_only_from_the_state_its_caller_saw(sqlite_client):
    cid = open_capture(sqlite_client)["id"]
    factory = sqlite_client.app.state.session_factory
    with factory() as db:
        assert move_capture(db, cid, ("open", None), status="finishing", finish_job_id="job-1")
        db.commit()
    with factory() as db:  # a second finish that still saw it open loses
        assert not move_capture(db, cid, ("open", None), status="finishing", finish_job_id="job-2")
        assert not move_capture(db, cid, ("finishing", "job-2"), status="finished", motion_id="m")
        assert move_capture(db, cid, ("finishing", "job-1"), status="open", finish_error="cancelled")
        db.commit()
    with factory() as db:
        c = db.get(Capture, cid)
        assert (c.status, c.finish_job_id, c.finish_error, c.motion_id) == ("open", "job-1", "cancelled", None)

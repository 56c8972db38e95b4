"""``services.publishing.publish`` without HTTP: a share of the current version, or a ``ServiceError``
that names the problem (the API answers it as it is: tests/backend/api/test_shares.py)."""

from __future__ import annotations

import pytest

from factories import add_version, make_animation
from kinegraph.db.models import Share
from kinegraph.services.errors import ServiceError
from kinegraph.services.publishing import new_share_token, publish


def test_publish_adds_a_share_of_the_current_version_and_refuses_naming_why(sqlite_client):
    app = sqlite_client.app
    anim = make_animation(sqlite_client)
    with app.state.session_factory() as db:
        with pytest.raises(ServiceError) as e:
            publish(db, anim["id"])
        assert e.value.status == 409 and e.value.code == "share.not_built" and "not been built" in e.value.detail
        with pytest.raises(ServiceError) as e:
            publish(db, "no-such-animation")
        assert e.value.status == 422 and "'no-such-animation'" in e.value.detail
        assert db.query(Share).count() == 0
    vid = add_version(app, anim["id"])
    with app.state.session_factory() as db:
        s = publish(db, anim["id"])
        db.commit()
        assert (s.animation_id, s.version_id) == (anim["id"], vid)
        assert len(s.token) == 32 and s.token != new_share_token()
        assert db.query(Share).count() == 1


def test_an_unknown_message_code_is_refused_when_raised():
    with pytest.raises(KeyError, match="share.nope"):
        ServiceError(409, code="share.nope")

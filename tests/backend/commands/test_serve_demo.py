"""`kinegraph serve --demo`: the demo animation is made, built and published once, idempotently."""

from __future__ import annotations

import io
import logging

from factories import make_settings


def test_demo_is_created_once_and_links_are_printed(tmp_path, monkeypatch, capsys):
    from kinegraph.app import prepare
    from kinegraph.commands import serve
    from kinegraph.motion.synth.synthetic import demo_motions

    monkeypatch.setattr(serve, "demo_motions", lambda: demo_motions()[:2])  # skeleton-only: fast
    settings = make_settings(tmp_path).model_copy(update={"admin_token": None})
    first = prepare(settings)
    assert first and first.startswith("kg_") and prepare(settings) is None  # generated once
    aid, token = serve.ensure_demo(settings)
    assert serve.ensure_demo(settings) == (aid, token)
    serve.print_links(settings, token)
    err = capsys.readouterr().err
    assert f"http://kiosk.test:8000/v/{token}" in err and "http://kiosk.test:8000/" in err
    assert "\u2588" in err or "\u2580" in err  # the QR code drawn with block characters
    from fastapi.testclient import TestClient

    from kinegraph.app import create_app

    with TestClient(create_app(settings, runner="inline")) as c:
        pub = c.get(f"/api/v1/public/{token}").json()
        assert pub["name"] == "demo" and len(pub["motions"]) == 2
        anims = c.get("/api/v1/animations", headers={"Authorization": f"Bearer {first}"}).json()
        assert len(anims) == 1


def test_share_tokens_are_redacted_in_the_access_log():
    from kinegraph.commands.serve import RedactShareTokens

    stream = io.StringIO()
    log = logging.getLogger("test-access")
    handler = logging.StreamHandler(stream)
    log.addHandler(handler)
    log.addFilter(RedactShareTokens())
    try:
        log.warning('%s - "%s %s HTTP/1.1" %d', "127.0.0.1", "GET", "/api/v1/public/Z8cb3q4kqLE7z7r_umscnj4CHpL79UsM/package/b0.bin", 200)
        log.warning("GET /v/Z8cb3q4kqLE7z7r_umscnj4CHpL79UsM")
    finally:
        log.removeHandler(handler)
    out = stream.getvalue()
    assert "Z8cb3q4k" not in out and out.count("***") == 2


def test_links_printed_for_a_loopback_server_are_reachable_on_this_machine(tmp_path, capsys):
    from kinegraph.commands import serve

    local = make_settings(tmp_path, host="127.0.0.1", port=8765).model_copy(update={"public_base_url": "http://192.0.2.2:8765"})
    serve.print_links(local, "TOKEN123")
    err = capsys.readouterr().err
    # bound to loopback, the LAN address refuses connections: editor and API point at 127.0.0.1 ...
    assert "editor:  http://127.0.0.1:8765/" in err and "API:     http://127.0.0.1:8765/docs" in err
    assert "http://192.0.2.2:8765/v/TOKEN123" in err  # ... while the share link stays the tablets' address
    lan = make_settings(tmp_path, host="0.0.0.0", port=8765).model_copy(update={"public_base_url": "http://192.0.2.2:8765"})
    serve.print_links(lan, None)
    assert "editor:  http://192.0.2.2:8765/" in capsys.readouterr().err

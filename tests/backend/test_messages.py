"""Server messages as codes (issue 15, item 2): every code the server can send is in the catalogue
(the editor's translations are checked against it by tests/web/editor/messages.test.mjs), errors
answer with code and parameters beside the English ``detail``, health sends one message per warning."""

from __future__ import annotations

import re
import string

from kgtest import REPO
from kinegraph.messages import CODES, text

BACKEND = REPO / "backend" / "kinegraph"
USES = re.compile(r"""(?:code=|\.coded\(|coded\()\s*["']([a-z_.]+)["']""")


def used_codes() -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for p in BACKEND.rglob("*.py"):
        for code in USES.findall(p.read_text()):
            found.setdefault(code, []).append(str(p.relative_to(BACKEND)))
    # codes chosen by a conditional (code = "a" if ... else "b") are string literals of the catalogue's form
    for p in (BACKEND / "motion" / "graph" / "health.py", BACKEND / "jobs" / "functions.py"):
        for code in re.findall(r'"((?:health|job|body)\.[a-z_]+)"', p.read_text()):
            found.setdefault(code, []).append(str(p.relative_to(BACKEND)))
    return found


def test_every_code_used_is_in_the_catalogue_and_every_template_formats():
    used = used_codes()
    assert len(used) >= 30, sorted(used)
    unknown = {c: where for c, where in used.items() if c not in CODES}
    assert not unknown, f"codes used but not in kinegraph.messages.CODES: {unknown}"
    for code, template in CODES.items():
        fields = {f for _, f, _, _ in string.Formatter().parse(template) if f}
        text(code, **{f: 1.5 if f in ("cost_per_joint", "threshold_ratio", "blend_s") else "x" for f in fields})


def test_errors_answer_with_a_code_and_the_english_detail(sqlite_client):
    from factories import auth

    c = sqlite_client
    r = c.get("/api/v1/motions/nope", headers=auth())
    assert r.status_code == 404
    assert r.json() == {"detail": "no motion with id 'nope'", "code": "not_found", "params": {"what": "motion", "id": "nope"}}
    r = c.post("/api/v1/motions", files={"file": ("x.csv", b"", "text/csv")}, headers=auth())
    assert (r.status_code, r.json()["code"]) == (422, "upload.empty")
    r = c.post("/api/v1/motions", files={"file": ("x.bvh", b"HIERARCHY\nROOT", "text/plain")}, headers=auth())
    assert r.status_code == 422 and r.json()["code"] == "upload.unreadable"
    assert r.json()["params"]["reason"] == r.json()["detail"]
    r = c.post("/api/v1/animations", json={"name": ""}, headers=auth())
    assert r.status_code == 422 and r.json()["code"] == "invalid_request" and "name" in r.json()["params"]["fields"]
    assert isinstance(r.json()["detail"], list)  # FastAPI's own account, as before


def test_health_sends_one_coded_message_per_warning():
    from kinegraph.motion.synth.synthetic import demo_motions
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    result = build_graph(demo_motions()[:2], preset("paper"))
    h = result.to_json()["health"]
    assert len(h["messages"]) == len(h["warnings"]) > 0
    for m, w in zip(h["messages"], h["warnings"]):
        assert m["code"] in CODES
        for v in m["params"].values():
            if isinstance(v, str):
                assert v in w, (m, w)

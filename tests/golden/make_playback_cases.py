"""Golden playback cases: the /2 playback rules answered by the Python reference, for the JavaScript player.

Writes ``tests/golden/playback_cases.json``: for real graphs (``build_graph`` with the default
preset on the nine Kinder-Gator exercises of p577 and of p565) and for a small hand-made graph
that exercises every rule of backend/docs/graph-json.md "Playback (format /2)", the answers of
``kinegraph.motion.graph.playback`` (``PlaybackModel``, ``Player``):

- ``graph``: the graph in the viewer manifest's shape (only what playback needs: ``start``,
  motions ``{id, name, frames, loop: {start, end, n, alignment} | null, range}``, transitions
  ``{from, to, from_frame, to_frame, n, alignment}``; alignments as ``{matrix}``, row-major);
- ``lo``/``hi`` per motion, ``steps_to_reach`` (G_b per target, null = never), ``reach``;
- ``plans``: ``{from, frame, r, to}`` -> ``{transition, wait, frame_wait, first_wait, route}`` or
  null, for a sample of tap moments, landings, the ends of the shown range and moments inside
  transitions, times every target;
- ``tap_waits``: per ordered pair, the waits of a request at every tap moment (``taps``);
- ``scripts``: a reset, requests at given steps (``{step, motion}``: made after that many steps),
  optionally transitions kept unavailable, then N steps: the shown ``(motion, frame, edge, k)``
  of every step (flat), each request's answer, the events and the final world matrix (row-major).

Every answer is computed from the stored ``graph`` (``model_from_graph_json``), so
``tests/backend/motion/graph/test_playback_golden.py`` recomputes the file from it and
``tests/web/viewer/golden.test.mjs`` checks ``viewer/src/player.js`` against it.

Regenerate (one command, from the repository root; needs ../shared/datasets):

    .venv/bin/python tests/golden/make_playback_cases.py

Run it, check the diff and commit the JSON whenever the graphs the pipeline builds change (loops,
the transition search, splice half-widths, bridges, floor alignment — e.g. when the new
transition search lands) or the playback rules change (playback.py and player.js together);
``--check`` only reports whether the stored file is current (exit status 1 when not). The
golden test fails with "regenerate" when playback.py's answers on the stored graphs changed.
Works with graph.json of format /1 or /2 from ``GraphResult.to_json`` (read through
``model_from_graph_json``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Mapping

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
OUT = HERE / "playback_cases.json"
FORMAT = "kinegraph.playback-cases/1"

KG = ("06-Raise-your-arm", "10-Put-your-hands-on-your-hips-and-lean", "12-Put-your-hands-on-your-hips-and-twist",
      "13-Touch-your-toes", "14-Do-a-forward-lunge", "15-Lift-your-leg", "17-Walk-in-place", "19-Run-in-place",
      "23-Do-two-jumping-jacks")
PERSONS = ("p577", "p565")

if str(REPO / "backend") not in sys.path:
    sys.path.insert(0, str(REPO / "backend"))

from kinegraph.motion.graph.playback import PlaybackModel, model_from_graph_json  # noqa: E402
from kinegraph.motion.graph.player import Player  # noqa: E402


# ---------------------------------------------------------------------------- graphs
def _alignment(matrix: Any) -> dict | None:
    return None if matrix is None else {"matrix": [[float(v) for v in row] for row in matrix]}


def playback_graph(doc: Mapping[str, Any]) -> dict:
    """The manifest-like playback graph of a graph.json document (/1 or /2): what playback needs."""
    md = model_from_graph_json(doc)
    ids = [m["id"] for m in doc["motions"]]
    motions = []
    for i, m in enumerate(doc["motions"]):
        if m.get("range") is not None and list(m["range"]) != [md.lo[i], md.hi[i]]:
            raise ValueError(f"graph.json range of {ids[i]} is {m['range']}, the playback model gives {[md.lo[i], md.hi[i]]}")
        lp = md.loops[i]
        motions.append({
            "id": ids[i],
            "name": m.get("name") or ids[i],
            "frames": md.F[i],
            "loop": None if lp is None else {"start": lp.q1, "end": lp.p, "n": lp.n, "alignment": _alignment(lp.matrix)},
            "range": [md.lo[i], md.hi[i]],
        })
    transitions = [{"from": ids[t.source], "to": ids[t.target], "from_frame": t.p, "to_frame": t.q1, "n": t.n,
                    "alignment": _alignment(t.matrix)} for t in md.trans]
    return {"fps": float(doc["fps"]), "start": {"motion": ids[md.start[0]], "frame": md.start[1]},
            "motions": motions, "transitions": transitions}


def _turn(angle: float, tx: float, tz: float) -> dict:
    c, s = math.cos(angle), math.sin(angle)
    return {"matrix": [[c, 0.0, s, tx], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, tz], [0.0, 0.0, 0.0, 1.0]]}


def hand_graph() -> dict:
    """A small graph exercising every rule.

    m1 loopless start motion (start frame 5; the home rule), m2 a walking loop with an alignment
    (world accumulates each pass), m3 an unspliced loop (n = 0), m4 a dead end (rule 4 cuts
    between its two landings), m5 a loop with an exit after its end (t7) and a landing before its
    start (t4) and a skip within it toward that exit (t13), m6 loopless with a landing after its
    only exit (t9: rule 4, then home). t1 and t3 are n = 0 transitions, t1 leaves after m2's loop
    end, t3 lands after m2's loop, t11 ties t2.
    """
    motions = [
        {"id": "m1", "name": "start without a loop", "frames": 60, "loop": None},
        {"id": "m2", "name": "walking loop", "frames": 100, "loop": {"start": 20, "end": 59, "n": 2, "alignment": _turn(0.1, 0.4, 0.05)}},
        {"id": "m3", "name": "unspliced loop", "frames": 90, "loop": {"start": 10, "end": 49, "n": 0, "alignment": None}},
        {"id": "m4", "name": "dead end", "frames": 50, "loop": None},
        {"id": "m5", "name": "late exit", "frames": 80, "loop": {"start": 30, "end": 69, "n": 2, "alignment": None}},
        {"id": "m6", "name": "landing after its exit", "frames": 70, "loop": None},
    ]
    T = [  # from, to, from_frame, to_frame, n, alignment
        ("m1", "m2", 31, 12, 2, _turn(-0.2, 0.1, 0.3)),  # 0: lands before m2's loop
        ("m2", "m3", 80, 20, 0, None),  # 1: n = 0, leaves after m2's loop end
        ("m2", "m4", 40, 10, 2, None),  # 2: into the dead end
        ("m3", "m2", 30, 70, 0, _turn(0.05, -0.2, 0.0)),  # 3: n = 0, lands after m2's loop
        ("m3", "m5", 40, 5, 2, None),  # 4: lands before m5's loop
        ("m2", "m1", 50, 10, 1, None),  # 5: into the loopless m1
        ("m3", "m4", 45, 30, 2, None),  # 6: the dead end's second landing
        ("m5", "m3", 75, 15, 2, None),  # 7: leaves after m5's loop end
        ("m5", "m6", 50, 20, 2, None),  # 8: lands before m6's exit
        ("m2", "m6", 45, 60, 2, None),  # 9: lands after m6's only exit
        ("m6", "m5", 41, 40, 1, _turn(-0.3, 0.0, -0.4)),  # 10: m6's only exit
        ("m2", "m4", 40, 10, 2, None),  # 11: the same as 2 (ties go to the lowest index)
        ("m5", "m1", 60, 40, 0, None),  # 12: lands in m1 after its exit
        ("m5", "m5", 36, 72, 2, None),  # 13: a skip, from m5's loop to just before its late exit t7
    ]
    doc = {"format": "kinegraph.graph/2", "fps": 30.0, "start": {"motion": "m1", "frame": 5}, "motions": motions,
           "transitions": [{"from": a, "to": b, "from_frame": p, "to_frame": q, "n": n, "alignment": al} for a, b, p, q, n, al in T]}
    return playback_graph(doc)


def datasets() -> Path:
    return Path(os.environ.get("KINEGRAPH_DATASETS", REPO.parent / "shared" / "datasets"))


def real_graph(person: str) -> dict:
    """``build_graph`` (default preset) of the nine Kinder-Gator exercises of one person."""
    from kinegraph.motion.io import load_motions
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    folder = datasets() / "kinect_v1" / "kindergator"
    motions = [load_motions(next(folder.glob(f"POSE-{person}_{k}*.csv")))[0] for k in KG]
    return playback_graph(build_graph(motions, preset("default")).to_json())


# ---------------------------------------------------------------------------- answers
def _num(x: float) -> int | None:
    return None if not math.isfinite(float(x)) else int(x)


def plan_json(p: Mapping[str, Any] | None) -> dict | None:
    if p is None:
        return None
    return {"transition": int(p["transition"]), "wait": _num(p["wait"]), "frame_wait": _num(p["frame_wait"]),
            "first_wait": _num(p["first_wait"]), "route": [int(k) for k in p["route"]]}


def plan_moments(md: PlaybackModel, a: int) -> list[tuple[int, int]]:
    """(frame, r) moments of motion a to plan from: a sample of its tap moments (all of its loop
    splice's), the landings of transitions into it (standing there, and just after their first
    frame), lo and hi, and past its loop's entry."""
    tp = md.taps(a)
    cap = [x for x in tp if x[1] == 0]
    out = [cap[int(i)] for i in np.unique(np.linspace(0, len(cap) - 1, min(6, len(cap))).round().astype(int))] if cap else []
    out += [x for x in tp if x[1] > 0]
    for k in md.into[a][:3]:
        t = md.trans[k]
        out += [(t.land, 0), (t.land, t.span)]
    out += [(md.lo[a], 0), (md.hi[a], 0)]
    lp = md.loops[a]
    if lp is not None and lp.entry < md.hi[a]:
        out.append((lp.entry, 0))
    seen, uniq = set(), []
    for x in out:
        if x not in seen:
            seen.add(x)
            uniq.append((int(x[0]), int(x[1])))
    return uniq


def run_script(md: PlaybackModel, ids: list[str], script: Mapping[str, Any]) -> dict:
    """Replay a script on ``Player``: the shown frames, the requests' answers, events, world."""
    unavailable = set(script.get("unavailable") or [])
    p = Player(md, available=(lambda u: u not in unavailable) if unavailable else None)
    if script.get("reset"):
        p.reset(ids.index(script["reset"]["motion"]), script["reset"].get("frame"))
    asks: dict[int, list[str]] = {}
    for q in script["requests"]:
        asks.setdefault(int(q["step"]), []).append(q["motion"])
    shown: list[int] = []
    answers = []
    for s in range(script["steps"] + 1):
        for b in asks.get(s, []):
            answers.append(plan_json(p.request(ids.index(b))))
        if s == script["steps"]:
            break
        p.step()
        shown.extend(int(v) for v in p.shown())
    return {"shown": shown, "answers": answers, "events": [[kind, ids[m], int(step)] for kind, m, step in p.events],
            "world": [[float(v) for v in row] for row in p.world]}


def _tour(md: PlaybackModel, ids: list[str], delays: list[int], steps: int) -> list[dict]:
    """Requests for every motion in turn (m2, m3, ..., m1; dead ends left out), each made a
    delay (cycling through ``delays``) after the previous one arrived or was given up (600
    steps)."""
    p = Player(md)
    R = md.reach()
    order = [b for b in list(range(1, md.M)) + [0] if R[b].sum() > 1]  # dead ends left out
    requests: list[dict] = []
    s = k = 0
    while s < steps:
        for _ in range(delays[k % len(delays)]):
            p.step()
            s += 1
        if s >= steps:
            break
        b = order[k % len(order)]
        k += 1
        requests.append({"step": s, "motion": ids[b]})
        p.request(b)
        asked = s
        while s < steps and p.target >= 0 and s - asked < 600:
            p.step()
            s += 1
    return requests


def _taps_in_flight(md: PlaybackModel, ids: list[str], steps: int, seed: int) -> list[dict]:
    """Requests at pseudo-random steps (every 5..80 steps, for random motions, dead ends left
    out): retargets while pending, requests inside edges, for the motion being played (cancels)."""
    rng = np.random.default_rng(seed)
    R = md.reach()
    live = [b for b in range(md.M) if R[b].sum() > 1]
    out, s = [], int(rng.integers(1, 40))
    while s < steps:
        out.append({"step": s, "motion": ids[live[int(rng.integers(0, len(live)))]]})
        s += int(rng.integers(5, 80))
    return out


def _inside_edge_requests(md: PlaybackModel, ids: list[str], steps: int) -> list[dict]:
    """Requests made while the player is inside an edge (spliced frame 1), for the motion after
    next in graph order (dead ends left out)."""
    p = Player(md)
    R = md.reach()
    live = [b for b in range(md.M) if R[b].sum() > 1]  # not dead ends
    out = []
    for s in range(steps):
        p.step()
        if p.frame == -1 and p.k == 1 and p.target < 0 and len(out) < 12:
            b = live[(live.index(p.heading) + 2) % len(live)] if p.heading in live else live[0]
            out.append({"step": s + 1, "motion": ids[b]})
            p.request(b)
    return out


def scripts_for(md: PlaybackModel, ids: list[str], hand: bool) -> list[dict]:
    steps = 1500
    sc = [
        {"name": "idle from the start", "reset": None, "requests": [], "steps": 600},
        {"name": "tour of every motion", "reset": None, "requests": _tour(md, ids, [0, 7, 23, 3], steps), "steps": steps},
        {"name": "taps at random moments", "reset": None, "requests": _taps_in_flight(md, ids, steps, 1), "steps": steps},
        {"name": "requests inside edges", "reset": None, "requests": _inside_edge_requests(md, ids, steps), "steps": steps},
    ]
    looped = [i for i in range(md.M) if md.loops[i] is not None]
    if looped:
        a = looped[-1]
        sc.append({"name": f"from {ids[a]}'s loop start", "reset": {"motion": ids[a], "frame": None},
                   "requests": _taps_in_flight(md, ids, 900, 2), "steps": 900})
    if hand:
        sc += [
            # the loop with an alignment walks on; then to the dead end (rule 4 there), requests from it fail
            {"name": "walk, then the dead end", "reset": {"motion": "m2", "frame": 20},
             "requests": [{"step": 130, "motion": "m4"}, {"step": 260, "motion": "m2"}], "steps": 400},
            # into m6 after its only exit (t9): plays to hi, cuts to lo, then heads home (m5) and
            # goes on to m3 through m5's exit after its loop end (t7)
            {"name": "landing after the exit, cut, home", "reset": {"motion": "m2", "frame": 44},
             "requests": [{"step": 0, "motion": "m6"}, {"step": 200, "motion": "m3"}], "steps": 500},
            # m3 -> m2 lands after m2's loop (t3, n = 0): plays to hi (the exit t1 at 81) and on
            {"name": "landing after a loop", "reset": {"motion": "m3", "frame": 25},
             "requests": [{"step": 0, "motion": "m2"}, {"step": 40, "motion": "m3"}], "steps": 300},
            # t4 (m3 -> m5) kept unavailable: m5 by way of m2 (t3, t9) and m6 (t10)
            {"name": "an unavailable first transition", "reset": {"motion": "m3", "frame": 12}, "unavailable": [4],
             "requests": [{"step": 3, "motion": "m5"}, {"step": 300, "motion": "m3"}], "steps": 500},
            # t1 unavailable too: availability only filters the first transition of a plan (the
            # routes are the whole graph's), so the player, heading for t1, circles m2 -> m1 -> m2
            # while t1 is missing (the reference's behaviour; a viewer's blocks do arrive)
            {"name": "an unavailable later transition", "reset": {"motion": "m3", "frame": 12}, "unavailable": [4, 1],
             "requests": [{"step": 3, "motion": "m5"}, {"step": 400, "motion": "m1"}], "steps": 600},
            # t0 unavailable: the loopless start cannot leave (no way home: rule 4 cuts), a request stays pending
            {"name": "no way home", "reset": None, "unavailable": [0],
             "requests": [{"step": 50, "motion": "m2"}], "steps": 150},
            # from m5's loop to m3: the skip t13 first (no arrival, the plan goes on), then t7
            {"name": "a skip on the way", "reset": {"motion": "m5", "frame": 31},
             "requests": [{"step": 0, "motion": "m3"}, {"step": 120, "motion": "m5"}], "steps": 300},
            # a visitor's request for the loopless m1 (arrive), then home to m2 (no event)
            {"name": "visit the loopless start", "reset": {"motion": "m2", "frame": 30},
             "requests": [{"step": 1, "motion": "m1"}], "steps": 300},
            {"name": "cancel and re-request", "reset": {"motion": "m3", "frame": 12},
             "requests": [{"step": 2, "motion": "m5"}, {"step": 10, "motion": "m3"}, {"step": 11, "motion": "m6"},
                          {"step": 12, "motion": "m1"}], "steps": 400},
        ]
    return sc


def case_of(name: str, source: str, graph: dict) -> dict:
    """Every answer for one graph, from the stored playback graph."""
    md = model_from_graph_json(graph)
    ids = [m["id"] for m in graph["motions"]]
    plans = []
    for a in range(md.M):
        for f, r in plan_moments(md, a):
            for b in range(md.M):
                plans.append({"from": ids[a], "frame": f, "r": r, "to": ids[b], "plan": plan_json(md.plan(b, a, f, r))})
    tap_waits = []
    for a in range(md.M):
        for b in range(md.M):
            if a == b:
                continue
            total, frame, first = md.tap_waits(a, b)
            tap_waits.append({"from": ids[a], "to": ids[b], "wait": [_num(v) for v in total],
                              "frame_wait": [_num(v) for v in frame], "first": [int(v) for v in first]})
    scripts = []
    for sc in scripts_for(md, ids, name == "hand-made"):
        scripts.append({**sc, **run_script(md, ids, sc)})
    return {
        "name": name,
        "source": source,
        "graph": graph,
        "lo": list(md.lo),
        "hi": list(md.hi),
        "taps": {ids[a]: [list(x) for x in md.taps(a)] for a in range(md.M)},
        "steps_to_reach": {ids[b]: [_num(v) for v in md.G(b)] for b in range(md.M)},
        "reach": [[bool(v) for v in row] for row in md.reach()],
        "plans": plans,
        "tap_waits": tap_waits,
        "scripts": scripts,
    }


def cases_of(graphs: list[tuple[str, str, dict]]) -> dict:
    return {"format": FORMAT, "made_by": "tests/golden/make_playback_cases.py",
            "cases": [case_of(name, source, g) for name, source, g in graphs]}


def graphs() -> list[tuple[str, str, dict]]:
    out = [("hand-made", "hand_graph() in tests/golden/make_playback_cases.py", hand_graph())]
    for person in PERSONS:
        out.append((f"kindergator-{person}", f"build_graph(preset('default')) of the nine Kinder-Gator exercises of {person}", real_graph(person)))
    return out


def stored_graphs(doc: Mapping[str, Any]) -> list[tuple[str, str, dict]]:
    return [(c["name"], c["source"], c["graph"]) for c in doc["cases"]]


def dumps(doc: Mapping[str, Any]) -> str:
    """One line per case field (diffable by section), compact inside."""
    compact = {"separators": (",", ":"), "allow_nan": False}
    lines = ["{", f' "format": {json.dumps(doc["format"])},', f' "made_by": {json.dumps(doc["made_by"])},', ' "cases": [']
    for ci, c in enumerate(doc["cases"]):
        lines.append("  {")
        keys = list(c)
        for ki, k in enumerate(keys):
            if k == "scripts":
                lines.append('   "scripts": [')
                for si, s in enumerate(c[k]):
                    lines.append("    " + json.dumps(s, **compact) + ("," if si < len(c[k]) - 1 else ""))
                lines.append("   ]" + ("," if ki < len(keys) - 1 else ""))
            else:
                lines.append(f"   {json.dumps(k)}: {json.dumps(c[k], **compact)}" + ("," if ki < len(keys) - 1 else ""))
        lines.append("  }" + ("," if ci < len(doc["cases"]) - 1 else ""))
    lines += [" ]", "}"]
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only tell whether the stored file is current")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    text = dumps(cases_of(graphs()))
    if args.check:
        same = args.out.exists() and args.out.read_text() == text
        print(f"{args.out}: {'current' if same else 'out of date: run tests/golden/make_playback_cases.py'}")
        return 0 if same else 1
    args.out.write_text(text)
    doc = json.loads(text)
    for c in doc["cases"]:
        print(f"{c['name']}: {len(c['graph']['motions'])} motions, {len(c['graph']['transitions'])} transitions, "
              f"{len(c['plans'])} plans, {len(c['scripts'])} scripts")
    print(f"wrote {args.out} ({len(text) / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

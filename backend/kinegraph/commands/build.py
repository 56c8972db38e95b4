"""``kinegraph build FILE... --out DIR``: build the motion graph of some recordings."""

from __future__ import annotations

import argparse
from pathlib import Path

from kinegraph.commands import CLIError
from kinegraph.motion.params import GraphParams, PRESETS, preset, with_overrides

HELP = "build the motion graph of recordings into DIR/graph.json (+ spliced frames)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE", help="recordings (Kinder-Gator, MSRC-12, MSR Action3D, UTKinect, BVH, kinegraph .npz)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for graph.json and graph.npz (its arrays)")
    p.add_argument("--preset", default="default", choices=sorted(PRESETS), help="'paper' = the paper taken literally; 'default' = with the fixes (default)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="override a parameter, e.g. loops.min_period_fraction=0.9 (repeatable)")
    p.add_argument("--read", action="append", default=[], metavar="NAME=VALUE",
                   help="a reader option for every FILE, e.g. unit_scale=cm or unit_scale=0.01 (BVH, Kinect v2 CSV), "
                        "up=z (BVH), body=all or body=1 (NTU, Azure Kinect), time_unit=ms (Kinect v2 CSV); default: "
                        "inferred, and said in the summary (repeatable)")
    p.add_argument("--fps", type=float, default=None,
                   help="graph frame rate (default 30); window and splice.n count frames (the paper's values are for 30 fps), "
                        "so scale them with it, e.g. --fps 120 --param window=20 --param splice.n=8")


def make_params(preset_name: str, overrides: list[str], fps: float | None) -> GraphParams:
    """Parameters from a preset, ``NAME=VALUE`` overrides and an optional fps."""
    params = preset(preset_name)
    ov = list(overrides)
    if fps is not None:
        ov.append(f"fps={fps}")
    return with_overrides(params, ov) if ov else params


def reader_options(items: list[str]) -> dict[str, str]:
    """``["unit_scale=cm", "up=z"]`` -> ``{"unit_scale": "cm", "up": "z"}``; the readers check the values."""
    opts: dict[str, str] = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name.strip() or not value.strip():
            raise CLIError(f"--read {item!r}: expected NAME=VALUE, e.g. --read unit_scale=cm")
        opts[name.strip()] = value.strip()
    return opts


def reading_line(m) -> str:
    """How a file was read, when a reader decided something (unit, up axis, body)."""
    from kinegraph.motion.io.units import reading_summary

    r = reading_summary(m.meta)
    if not {"unit", "up_axis", "body_id"} & set(r):
        return ""  # nothing was decided (a native file, a fixed-layout Kinect v1 format)
    parts = []
    if "unit" in r:
        parts.append(f"unit {r['unit']} ({r.get('unit_by', '')})")
    if "up_axis" in r:
        parts.append(f"{r['up_axis']} up ({r.get('up_by', '')})")
    if "height_m" in r:
        parts.append(f"{r['height_m']:.2f} m tall")
    if "body_id" in r:
        parts.append(f"body {r.get('body_index')} of {r.get('bodies')} (id {r['body_id']})")
    if "warning" in r:
        parts.append(f"warning: {r['warning']}")
    return f"  read {m.name}: " + "; ".join(parts) if parts else ""


def _f(x, fmt: str = ".3f") -> str:
    """A figure, or "-" when there is none (None, or NaN: e.g. a median over zero junctions)."""
    return "-" if x is None or x != x else format(x, fmt)


def format_summary(result) -> str:
    """Readable summary of a GraphResult: motions and loops, transitions, quality, health."""
    lines = []
    fps = result.params.fps
    lines.append(f"motion graph ({result.params.name} preset, {fps:g} fps, window N={result.params.window}, splice n={result.params.splice.n})")
    lines.append("motions:")
    for i, m in enumerate(result.motions):
        lp = result.loops[i]
        a = result.analysis[i] if result.analysis else {}
        per = a.get("period")
        head = f"  {result.ids[i]:<4} {m.name[:34]:<34} {m.n_frames:>6} frames"
        if lp is None:
            why = a.get("no_loop_reason") or "no acceptable loop"
            lines.append(f"{head}  no loop ({why})")
        else:
            q = result.loop_quality[i] or {}
            lines.append(
                f"{head}  loop {lp.start}..{lp.end} ({lp.length} frames, {lp.length / fps:.2f} s)"
                f" cost {lp.cost:.3f} m; period {per if per else '-'} frames; seam jerk {_f(q.get('seam_jerk_before'), '.2f')} -> {_f(q.get('seam_jerk_after'), '.2f')}"
            )
    ns = sum(1 for t in result.transitions if t.source == t.target)
    between = len(result.transitions) - ns
    lines.append(f"transitions: {between} between motions" + (f", {ns} skips within a motion" if ns else ""))
    for k, t in enumerate(result.transitions):
        q = result.transition_quality[k] or {}
        al = ""
        if t.alignment is not None:
            tx, _, tz = t.alignment.translation
            al = f" aligned {t.alignment.angle * 57.2958:+.1f} deg, ({tx:+.2f}, {tz:+.2f}) m"
        br = f"  bridge ({t.purpose or 'synthesized'}, blend {2 * (t.n or 0) / fps:.2f} s)" if t.synthesized else ("  skip" if t.source == t.target else "")
        lines.append(
            f"  {result.ids[t.source]}:{t.from_frame} -> {result.ids[t.target]}:{t.to_frame}  cost {t.cost:.3f} m"
            f"  seam jerk {_f(q.get('seam_jerk_before'), '.2f')} -> {_f(q.get('seam_jerk_after'), '.2f')}{al}{br}"
        )
    qu = result.quality
    sj = qu.get("seam_jerk", {})
    lines.append("quality:")
    lines.append(f"  seam jerk (1.0 = as smooth as the capture): median {_f(sj.get('before_median'), '.2f')} -> {_f(sj.get('after_median'), '.2f')},"
                 f" worst {_f(sj.get('before_max'), '.2f')} -> {_f(sj.get('after_max'), '.2f')} over {sj.get('edges', 0)} junctions")
    lines.append(f"  switch latency (tap while a loop plays -> first frame of the motion asked for): median {_f(qu.get('latency_median_s'), '.2f')} s,"
                 f" worst {_f(qu.get('latency_worst_s'), '.2f')} s; to its loop: median {_f(qu.get('loop_latency_median_s'), '.2f')} s,"
                 f" worst {_f(qu.get('loop_latency_worst_s'), '.2f')} s")
    if qu.get("oneshot_latency_median_s") is not None:
        lines.append(f"  switch latency from a tap while a motion without a loop plays through: median {_f(qu.get('oneshot_latency_median_s'), '.2f')} s,"
                     f" worst {_f(qu.get('oneshot_latency_worst_s'), '.2f')} s")
    nb = sum(1 for t in result.transitions if t.synthesized)
    if nb:
        lines.append(f"  bridges: {nb} of {between} transitions between motions synthesized ({_f(100 * nb / max(between, 1), '.0f')} %),"
                     f" seam jerk after splicing at most {_f(sj.get('bridges_after_max'), '.2f')}")
    if len(result.motions) > 1:
        lines.append(f"  reachability: {qu.get('reachability', 0.0) * 100:.0f} % of ordered motion pairs")
    else:  # no ordered pair: a share would be vacuous
        lines.append("  reachability: - (one motion, no pairs to connect)")
    lines += _cloud_lines(result)
    if result.health.warnings:
        lines.append("health warnings:")
        lines += [f"  - {w}" for w in result.health.warnings]
    else:
        lines.append("health: every motion reaches every other")
    return "\n".join(lines)


def _cloud_lines(result) -> list[str]:
    """Cloud figures (docs/clouds.md): repair, fit error of shown frames, shape gap, deformation."""
    cl = result.quality.get("clouds")
    if not cl or result.repair is None:
        return []
    rs = result.repair.summary()
    fb, fa = cl.get("fit_shown_before", {}), cl.get("fit_shown_after", {})
    gb, ga = cl.get("shape_gap_before", {}), cl.get("shape_gap_after", {})
    dh = cl.get("deform", {})
    pct = lambda x: "-" if x is None or x != x else f"{100 * x:.1f} %"
    return [
        f"  cloud repair: {pct(rs.get('suspect_share'))} frames suspect, {pct(rs.get('replaced_share'))} replaced by an exemplar,"
        f" {pct(rs.get('excluded_share'))} excluded from loops/transitions",
        f"  fit error of shown frames: mean {_f(fb.get('mean'))} -> {_f(fa.get('mean'))} m, above threshold {pct(fb.get('above_share'))} -> {pct(fa.get('above_share'))}",
        f"  shape gap (1.0 = an ordinary captured step): median {_f(gb.get('median'), '.2f')} -> {_f(ga.get('median'), '.2f')},"
        f" worst {_f(gb.get('max'), '.2f')} -> {_f(ga.get('max'), '.2f')} over {gb.get('count', 0)} junctions (before -> after deformation)",
        f"  deformation: handle residual {_f((dh.get('handle_residual_m') or {}).get('mean'), '.4f')} m,"
        f" edge-length distortion {pct((dh.get('edge_distortion') or {}).get('mean'))}",
    ]


def run(args: argparse.Namespace) -> int:
    from kinegraph.motion.io import load_motions
    from kinegraph.motion.pipeline import build_graph

    params = make_params(args.preset, args.param, args.fps)
    opts = reader_options(args.read)
    motions, notes = [], []
    for f in args.files:
        path = Path(f)
        if not path.exists():
            raise CLIError(f"{f}: no such file")
        try:
            read = load_motions(path, **opts)
        except TypeError as exc:  # an option this file's format does not take
            raise CLIError(f"{f}: {exc} (--read applies to every FILE)") from None
        notes += [line for m in read if (line := reading_line(m))]
        motions += read
    if not motions:
        raise CLIError("the files hold no motions")
    result = build_graph(motions, params)
    out = result.save(args.out)
    if notes:
        print("how the files were read (override with --read NAME=VALUE):")
        print("\n".join(notes))
    print(format_summary(result))
    print(f"wrote {out} and the spliced frames beside it")
    return 0

"""Messages the server shows to authors, as codes plus parameters (issue 15, item 2).

The editor renders each code in the author's language (``frontend/src/server-messages.js``, English
and Japanese); scripts read the English sentence, which stays where it always was (an error's
``detail``, a job's ``error``, health ``warnings``). A message is ``{"code", "params"}``;
``text(code, **params)`` is its English. Every code the server sends is in ``CODES`` and has both
translations in the editor (tests/web/editor/messages.test.mjs fails otherwise).

Parameters hold plain values (numbers, ids, names, lists of them); a ``reason`` / ``detail`` parameter
holds a sentence that has no code of its own (a file reader's account of a bad line, an error from
the core), which the translations quote as it is.
"""

from __future__ import annotations

from typing import Any

#: code -> English template (``str.format`` fields are the parameters)
CODES: dict[str, str] = {
    # ------------------------------------------------------------ API errors
    "not_found": "no {what} with id {id!r}",
    "auth.bad_header": "Authorization header must be 'Bearer <token>'",
    "auth.needs_token": "this route needs 'Authorization: Bearer <token>' with an account token",
    "auth.unknown_token": "unknown or revoked token",
    "auth.scope": "a {kind} token may not do this (needs the {scope!r} scope)",
    "invalid_input": "{detail}",
    "invalid_request": "some values are missing or wrong: {fields}",
    "upload.too_large": "file is over the limit of {limit} bytes",
    "upload.empty": "the uploaded file is empty",
    "upload.option_not_taken": "{file}: {reason}; leave it unset for this file",
    "upload.unreadable": "{reason}",
    "upload.no_motion": "{file}: no motion found in the file",
    "upload.no_usable_frame": "{file}: no usable frame: none of the {frames} frames of {name!r} has a tracked skeleton, "
                              "and there is no cloud; nothing was stored",
    "motion.in_use": "motion is used by animation(s) {animations}; remove it from them first",
    "motion.nothing_to_change": "nothing to change: give name and/or synthetic_body",
    "motion.frame_range": "frame range {start}..{stop} is outside 0..{frames}; use start < stop <= {frames}",
    "animation.not_built": "the animation has not been built yet; POST /api/v1/animations/{{id}}/build",
    "animation.unknown_motions": "unknown motion id(s) {ids}; upload them first (POST /api/v1/motions)",
    "animation.motion_twice": "motion_ids lists a motion twice",
    "animation.no_edits": "nothing to change: give loops and/or transitions",
    "share.unknown_animation": "no animation with id {id!r}",
    "share.not_built": "the animation has not been built yet; build it before publishing",
    "share.revoked_update": "the share is revoked; publish a new one",
    "share.no_version": "the animation has no built version",
    "share.revoked": "the share is revoked",
    "job.already_ended": "the job has already ended ({status})",
    "heatmap.unknown_motion": "{name}={id!r} is not a motion of this graph; use one of {ids}",
    "heatmap.no_skeletons": "this version has no stored skeletons; build the animation again",
    "package.no_file": "no package file {name!r}",
    "package.no_file_start": "no package file {name!r}; start from manifest.json",
    "package.none": "this version has no viewer package (the encoder was not available when it was built); build the "
                    "animation again",
    "agent.info_too_large": "info is larger than 8 KiB; send a short summary",
    "agent.start_needs_name": "a start command needs the take's name",
    "agent.no_command": "no command {id!r} for this agent",
    "agent.not_its_capture": "capture_id {id!r} is not a capture this agent opened",
    "export.format": "unsupported export format {format!r}; choose one of {formats}",
    "export.motion_and_route": "give either motion or route, not both",
    "export.unknown_motion": "unknown motion id {id!r}; the graph has {ids}",
    "export.empty_route": "the route is empty; give motion ids, e.g. [\"m1\", \"m2\"]",
    "export.unknown_route_motions": "unknown motion id(s) {unknown} in the route; the graph has {ids}",
    "export.unreachable": "motion {target!r} cannot be reached from {source!r} in this graph (see its health); "
                          "leave it out of the route or change the graph",
    "export.video_options": "width, height and fps are options of the video formats (mp4, gif, webp)",
    "export.not_found": "no export with id {id!r} of this animation",
    "export.running": "the export is still {status} ({stage}, {percent} %); download it when its status is succeeded",
    "export.ended": "the export ended {status}: {error}; start it again",
    "export.no_file": "no file {name!r} in this export; it has {files}",
    # ------------------------------------------------------------ job errors
    "job.failed": "{detail}",
    "job.internal": "internal error {kind}: {detail}",
    "job.unknown_kind": "unknown job kind {kind!r}",
    "job.animation_deleted": "the animation of this job was deleted",
    "job.motions_deleted": "motion(s) {ids} of the animation were deleted; edit the animation's motion list",
    "job.version_gone": "the version these edits apply to no longer exists; build the animation again",
    "job.deleted_during_build": "the animation was deleted while it was being built",
    "job.package_failed": "the viewer package could not be encoded: {reason}",
    "body.motion_deleted": "motion {id} was deleted before its body was rendered",
    "body.has_cloud": "motion {name!r} has a cloud already; a synthetic body is only made for a take without one",
    "body.not_wanted": "motion {name!r} no longer wants this synthetic body (turned off or asked again)",
    "body.changed": "the motion changed while its body was rendered (deleted, or its body turned off); nothing was stored",
    "body.missing_joints": "the actor needs all 20 Kinect v1 joints; motion {name!r} lacks {missing}",
    "body.no_skeleton": "motion {name!r} has no valid frame: the actor needs a skeleton to pose",
    # ------------------------------------------------------------ graph health (motion/graph/health.py)
    "health.unusable_transition": "transition {source} -> {target} (frame {from_frame} -> {to_frame}) can never be "
                                  "taken: no way into {source} passes frame {from_frame} before it",
    "health.lands_after_loop": "transition {source} -> {target} lands at frame {to_frame}, after {target}'s loop end "
                               "{loop_end}: the player plays on and cuts back to the loop start",
    "health.bridge_join": "bridge {source} -> {target} (frame {from_frame} -> {to_frame}) was synthesized to connect "
                          "the graph: cost {cost_per_joint} m per joint, {threshold_ratio} x the threshold, blended "
                          "over {blend_s} s",
    "health.bridge_shortcut": "bridge {source} -> {target} (frame {from_frame} -> {to_frame}) was synthesized to "
                              "shorten switch waits: cost {cost_per_joint} m per joint, {threshold_ratio} x the "
                              "threshold, blended over {blend_s} s",
    "health.no_loop": "{motion} has no loop: it plays through once, then the player heads back to a motion with a loop",
    "health.dead_end": "{motion} is a dead end: no other motion can be reached from it, so a viewer who reaches it "
                       "cannot switch away",
    "health.unreachable": "{motion} is unreachable: no other motion leads to it",
    "health.no_way": "no way from (motion, motion): {pairs}",
    "health.pairs_missing": "{missing} of {pairs} ordered motion pairs have no way between them",
}


def text(code: str, **params: Any) -> str:
    """The English sentence of ``code`` with ``params`` (KeyError for an unknown code)."""
    return CODES[code].format(**params)


def message(code: str, **params: Any) -> dict[str, Any]:
    """``{"code", "params"}`` of a message (the code must be known)."""
    if code not in CODES:
        raise KeyError(f"unknown message code {code!r}; add it to kinegraph.messages.CODES and the editor's translations")
    return {"code": code, "params": params}

"""Run in the agent's environment: MediaPipe Pose for real on the photographed person composed
into an RGB-D frame; prints JSON (landmarks, lifted Kinect v1 joints, video-mode timing)."""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

from kinegraph_capture.frames import Frame
from kinegraph_capture.photo import PhotoScene
from kinegraph_capture.sources.freenect import FreenectCalibration
from kinegraph_capture.trackers import MediaPipeLifter


def main(video_frames: int) -> None:
    k = FreenectCalibration().rgb_intrinsics()
    scene = PhotoScene(k)
    depth, rgb, person = scene.frame(0)
    still = MediaPipeLifter(k, static_image_mode=True)
    lm, vis = still.landmarks(rgb)
    joints, conf = still(Frame(0, 0, depth, color=rgb))
    out = {"landmarks_px": lm.tolist(), "visibility": vis.tolist(), "joints": joints.tolist(), "conf": conf.tolist(),
           "still_ms": round(1000 * still.seconds[0], 1), "dropped": still.dropped_joints,
           "on_person": [bool(person[min(max(int(round(v)), 0), 479), min(max(int(round(u)), 0), 639)]) for u, v in lm],
           "cpus": os.cpu_count()}
    still.close()
    video = MediaPipeLifter(k)                       # video mode, as a take runs it
    found = 0
    for i in range(video_frames):
        d, c, _ = scene.frame(i)
        j, cf = video(Frame(i, i * 33_333, d, color=c))
        found += int(cf.any())
    sec = list(video.seconds)[3:]                    # the first calls include the detector's start
    out.update(video_ms_median=round(1000 * float(np.median(sec)), 1),
               video_ms_p90=round(1000 * float(np.percentile(sec, 90)), 1), video_frames=video_frames, video_found=found)
    video.close()
    print(json.dumps(out))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)

"""Benchmark: PBGM rendering at the full profile (1920×1080) and peak memory.

    .venv/bin/python benchmarks/bench_render.py [--frames 240] [--jobs 2]

Renders and encodes ``--frames`` frames of the undamaged case's full-profile
video (streamed to the writer, as ``generate_case`` does) and prints frames
per second with 1 and with ``--jobs`` processes (their ratio is the parallel
speed-up, measured in the same run), the per-frame cost of rendering alone,
and the peak resident memory of the parent and of the worker processes.
Target: at least 10 frames/s, so the 11 full cases (1440 frames
each) take under 30 minutes.
"""
from __future__ import annotations

import argparse
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from trussnb.synth.camera import camera_from_params
from trussnb.synth.world import case_model
from trussnb.io.params import load_params
from trussnb.synth.pbgm import render_video
from trussnb.synth.render import Renderer
from trussnb.synth.response import ambient_response


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=240)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    p = load_params("undamaged", "full")
    cm = case_model(p)
    truth = ambient_response(cm, p, n_frames=a.frames)
    u, rot = truth.displacement.values, truth.rotation_angle.values
    t0 = time.perf_counter()
    r = Renderer(cm.model.truss, camera_from_params(p), seed=p.seed,
                 max_motion=1.5 * float(np.abs(u).max()) + 1e-3)
    setup = time.perf_counter() - t0
    times = []
    for i in range(9):
        t0 = time.perf_counter()
        r.render(u[i], rot[i], noise_sigma=p["video.noise_sigma"])
        times.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as d:
        kw = dict(fps=p["video.fps"], codec=p["video.codec"],
                  noise_sigma=p["video.noise_sigma"], seed=1, progress=False)
        n1 = min(a.frames, 48)
        fps1 = render_video(r, u[:n1], rot[:n1], Path(d) / "one.avi", jobs=1, **kw)
        fpsn = render_video(r, u, rot, Path(d) / "many.avi", jobs=a.jobs, **kw)
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"1920x1080, {len(r.frags.pix)} tube fragments, renderer set-up {setup:.1f} s")
    print(f"render one frame (median of 9)  : {1e3 * statistics.median(times):6.1f} ms")
    print(f"render + encode, 1 process      : {fps1:6.2f} frames/s ({n1} frames)")
    print(f"render + encode, {a.jobs} processes    : {fpsn:6.2f} frames/s ({a.frames} frames), "
          f"speed-up {fpsn / fps1:.2f}x; target 10 frames/s: "
          f"{'met' if fpsn >= 10 else 'NOT met'}")
    print(f"11 full cases x 1440 frames     : {11 * 1440 / fpsn / 60:6.1f} min (target < 30)")
    print(f"peak RSS: parent {own:.0f} MiB, largest worker {kids:.0f} MiB")


if __name__ == "__main__":
    sys.exit(main())

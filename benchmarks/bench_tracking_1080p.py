"""Benchmark: tracking speed at 1080p against decoding the same video, KLT and DIC.

    .venv/bin/python benchmarks/bench_tracking_1080p.py [--frames 240] [--repeat 3]

A 1920×1080 Motion-JPEG video (the package's default codec) of a band-limited
texture moving by a known sub-pixel vibration is written once (to /tmp). Then,
each ``--repeat`` times, in the same run: decode-only (``VideoReader``, every frame
to grey), the KLT tracking of 16 points with the schema's defaults
(``trussnb.stages.video_tracking.track_video``: frame screening, LK forward and
backward, filters) and the DIC of the same 16 points (``track_subsets``, 41 px
subsets). Printed: the medians in frames/s and the ratios tracking / decode
(targets: KLT ≥ 0.5, DIC ≥ 0.3), and each tracker's RMS error against the known
motion (a check that the speed was not bought with accuracy).
"""
from __future__ import annotations

import argparse
import statistics
import time
import warnings
from pathlib import Path

import numpy as np
from scipy import ndimage

from trussnb.io.video import VideoReader, VideoWriter
from trussnb.stages.track import tracking_settings
from trussnb.stages.video_tracking import track_subsets, track_video

W, H = 1920, 1080


def _video(path: Path, n: int) -> np.ndarray:
    """Write the video; return the known motion (n, 2) [px] (u, v)."""
    rng = np.random.default_rng(3)
    tex = ndimage.gaussian_filter(rng.standard_normal((H + 16, W + 16)), 2.0)
    tex = 128 + 50 * tex / tex.std()
    t = np.arange(n) / 120.0
    motion = np.c_[0.4 * np.sin(2 * np.pi * 3 * t), 0.7 * np.sin(2 * np.pi * 5 * t + 0.3)]
    with VideoWriter(path, 120.0, (W, H), codec="mjpg") as vw:
        for (u, v) in motion:
            f = ndimage.shift(tex, (v, u), order=3, mode="nearest")[8:8 + H, 8:8 + W]
            f = f + 1.5 * rng.standard_normal(f.shape)           # a camera's noise
            vw.write(np.clip(np.rint(f), 0, 255).astype(np.uint8))
    return motion


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=240)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    path = Path("/tmp/trussnb_bench_1080p.avi")
    motion = _video(path, a.frames)
    uu, vv = np.meshgrid(np.linspace(300, 1620, 4), np.linspace(200, 880, 4))
    pts = np.c_[uu.ravel(), vv.ravel()]
    labels = [f"P{k}" for k in range(len(pts))]
    s = tracking_settings(None, W)
    truth = motion - motion[0]
    rates = {"decode": [], "KLT": [], "DIC": []}
    errs = {}
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        with VideoReader(path) as v:
            n = sum(1 for _ in v)
        rates["decode"].append(n / (time.perf_counter() - t0))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            ds = track_video(path, pts, labels, settings=s, progress=False)
            rates["KLT"].append(n / (time.perf_counter() - t0))
            errs["KLT"] = float(np.sqrt(np.nanmean((ds.displacement_px.values
                                                    - truth[:, None]) ** 2)))
            t0 = time.perf_counter()
            dd = track_subsets(path, pts, labels, subset=s.roi_size, progress=False)
            rates["DIC"].append(n / (time.perf_counter() - t0))
            errs["DIC"] = float(np.sqrt(np.nanmean((dd.displacement_px.values
                                                    - truth[:, None]) ** 2)))
    med = {k: statistics.median(v) for k, v in rates.items()}
    print(f"1920x1080 MJPG, {n} frames, 16 points, median of {a.repeat}:")
    print(f"  decode only   {med['decode']:7.1f} frames/s")
    for k, target in (("KLT", 0.5), ("DIC", 0.3)):
        r = med[k] / med["decode"]
        print(f"  {k:<12}  {med[k]:7.1f} frames/s  = {r:.2f} x decode (target >= {target}: "
              f"{'met' if r >= target else 'missed'}); RMS error {errs[k]:.4f} px")


if __name__ == "__main__":
    main()

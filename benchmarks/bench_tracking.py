"""Benchmark: tracking rate against decode-only rate of the same video.

    .venv/bin/python benchmarks/bench_tracking.py [--case undamaged] [--profile full]

Needs the case's data and stages 01–02 (``notebooks/00``–``02`` or the
batch). Prints the decode-only frame rate, the whole tracking stage's frame
rate (16 ROIs, KLT forward and backward, filters) measured in the same run,
their ratio (target: at least 0.5), and the tracking error against
the truth (evaluation).
"""
from __future__ import annotations

import argparse
import time

from trussnb.evaluate import truth
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.io.video import VideoReader
from trussnb.stages.table import video_of
from trussnb.stages.track import track_case


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default="undamaged")
    ap.add_argument("--profile", default="full")
    a = ap.parse_args()
    p = load_params(a.case, a.profile)
    folder = case_dir(a.case, a.profile)
    video = video_of(p, folder)
    t0 = time.perf_counter()
    with VideoReader(video) as v:
        n = sum(1 for _ in v)
    decode = n / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    ds = track_case(p, progress=False, write=False)
    track = n / (time.perf_counter() - t0)
    err = truth.tracking_errors(folder, p, ds)
    print(f"{a.case} ({a.profile}): {n} frames, {ds.sizes['feature']} features in "
          f"{ds.sizes['point']} ROIs")
    print(f"decode only : {decode:7.1f} frames/s")
    print(f"tracking    : {track:7.1f} frames/s   ratio {track / decode:.2f} (target >= 0.5)")
    print(f"error std (tracked - true), mean over points: u "
          f"{float(err.error_std.sel(axis='u').mean()):.4f} px, v "
          f"{float(err.error_std.sel(axis='v').mean()):.4f} px "
          f"(true motion std v {float(err.true_std.sel(axis='v').mean()):.3f} px)")


if __name__ == "__main__":
    main()

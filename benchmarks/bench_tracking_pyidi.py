"""Benchmark: trussnb's tracking against pyidi's LucasKanade, same points and frames.

    bash benchmarks/setup_bench_env.sh            # once: .venv-bench with pyidi
    .venv-bench/bin/python benchmarks/bench_tracking_pyidi.py [--frames 300]

Both track the 16 GA-refined sensor points of the full-profile undamaged
case (stages 00-02 must have run) over the same first ``--frames`` frames,
against frame 0, with the same ROI size (41 px). pyidi's LucasKanade
registers the whole ROI as one template (ZNCC least squares, spline
interpolation); trussnb tracks the ROI's corner features with OpenCV's
pyramidal KLT and averages the kept ones. Prints wall time, speed ratio
(target: at least 20x) and the error std against the truth
(target: no worse).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from trussnb.io import conventions as cv
from trussnb.evaluate import truth
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.stages.video_tracking import track_video
from trussnb.stages.table import video_of
from trussnb.stages.track import tracking_settings


def main() -> None:
    import pyidi

    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=300)
    a = ap.parse_args()
    p = load_params("undamaged", "full")
    folder = case_dir("undamaged", "full")
    video = str(video_of(p, folder))
    g = cv.open_dataset(case_file(folder, "ga_refinement"))
    sel = g.role.values == "sensor"
    uv = g.refined_uv.values[sel]
    nodes = g.node.values[sel]
    labels = [str(x) for x in g.point.values[sel]]
    true = truth.true_pixel_displacement(folder, p, nodes)[: a.frames]
    s = tracking_settings(p, 1920)
    # warm the file cache and OpenCV's decoder first, untimed, so that neither
    # method pays the first read of the file (pyidi runs second)
    from trussnb.io.video import VideoReader
    with VideoReader(video) as vr:
        for k, _ in enumerate(vr):
            if k >= a.frames:
                break

    t0 = time.perf_counter()
    ds = track_video(video, uv, labels, settings=s, progress=False, max_frames=a.frames)
    t_ours = time.perf_counter() - t0
    e_ours = np.nanstd(ds.displacement_px.values - true, axis=0).mean(0)

    with tempfile.TemporaryDirectory() as tmp:
        link = Path(tmp) / "video.avi"
        link.symlink_to(Path(video).resolve())
        v = pyidi.VideoReader(str(link))
        lk = pyidi.LucasKanade(v)
        lk.set_points(np.round(uv[:, ::-1]).astype(int))          # (row, col)
        # warm-up: pyidi compiles its numba kernel on first use; not timed
        lk.get_displacements(roi_size=(s.roi_size, s.roi_size), processes=1,
                             frame_range=(0, 3, 1), show_pbar=False, verbose=0,
                             autosave=False)
        t0 = time.perf_counter()
        d = lk.get_displacements(roi_size=(s.roi_size, s.roi_size), processes=1,
                                 frame_range=(0, a.frames, 1), show_pbar=False, verbose=0,
                                 autosave=False)
        t_idi = time.perf_counter() - t0
    d = np.transpose(np.asarray(d), (1, 0, 2))[:, :, ::-1]          # (time, point, (u, v))
    # pyidi's displacement is of the ROI at the rounded point; truth is the node's
    e_idi = np.nanstd(d - true[: len(d)], axis=0).mean(0)
    print(f"{a.frames} frames, 16 ROIs of {s.roi_size} px")
    print(f"trussnb KLT : {t_ours:7.1f} s   error std u {e_ours[0]:.4f} px, v {e_ours[1]:.4f} px")
    print(f"pyidi LK    : {t_idi:7.1f} s   error std u {e_idi[0]:.4f} px, v {e_idi[1]:.4f} px")
    print(f"speed ratio : {t_idi / t_ours:.1f}x (target >= 20); error ratio v "
          f"{e_ours[1] / e_idi[1]:.2f} (target <= 1)")


if __name__ == "__main__":
    main()

"""How much ``python -m trussnb track``'s defaults changed when it took the schema's.

    .venv/bin/python benchmarks/measure_track_defaults.py [--case undamaged] [--profile quick]

Before, the command's defaults were its own (ROI 41 px, LK window
11 px, minimum feature distance 2.0 px, in px of the video); now they are
the schema's (``params/defaults.yaml``: minimum distance 3.0 px, sizes in px
of a 1920-wide image scaled to the video). Tracks a case's 16 GA-refined
sensor points (needs stages 00-02) with both and prints, per setting, the
settings, the sensors measured and the tracking error against the truth
(evaluation): the std over time of (tracked - true) pixel displacement,
mean over sensors.
"""
from __future__ import annotations

import argparse

import numpy as np

from trussnb.evaluate import truth
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.io.video import VideoReader
from trussnb.method.tracking import TrackingSettings
from trussnb.stages.video_tracking import track_video
from trussnb.stages.table import video_of
from trussnb.stages.track import tracking_settings

#: The command's own defaults, before it took the schema's (px of the video, not scaled).
OLD = dict(roi_size=41, detector="ME", max_features=60, quality_level=0.01, min_distance=2.0,
           win_size=11, levels=2, fb_max_px=0.3, rmse_filter=True, rmse_two_sided=False,
           svd_filter=True, svd_min=0.95, static_filter=False, redetect=False,
           dic_shape="affine", weighted=False)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default="undamaged")
    ap.add_argument("--profile", default="quick")
    a = ap.parse_args()
    p = load_params(a.case, a.profile)
    folder = case_dir(a.case, a.profile)
    video = video_of(p, folder)
    g = cv.open_dataset(case_file(folder, "ga_refinement"))
    sel = g.role.values == "sensor"
    uv, labels = g.refined_uv.values[sel], [str(x) for x in g.point.values[sel]]
    with VideoReader(video) as v:
        width = v.width
    runs = {"before: the command's own": TrackingSettings(**OLD),
            "before, minimum distance 3.0": TrackingSettings(**{**OLD, "min_distance": 3.0}),
            "now: the schema's, scaled": tracking_settings(None, width)}
    print(f"{a.case} ({a.profile}), {width} px wide")
    for name, s in runs.items():
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ds = track_video(video, uv, labels, settings=s, progress=False)
        ds = ds.assign_coords(node=("point", g.node.values[sel]))
        err = truth.tracking_errors(folder, p, ds)
        measured = int(np.isfinite(ds.displacement_px.values).all(axis=(0, 2)).sum())
        print(f"{name:<30} ROI {s.roi_size:>3} px, window {s.win_size:>2} px, min distance "
              f"{s.min_distance:.2f} px: {measured}/16 sensors, error std u "
              f"{float(err.error_std.sel(axis='u').mean()):.4f} px, v "
              f"{float(err.error_std.sel(axis='v').mean()):.4f} px")


if __name__ == "__main__":
    main()

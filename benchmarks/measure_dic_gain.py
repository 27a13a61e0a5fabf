"""The gain bias of the KLT tracker against the subset tracker.

    .venv/bin/python benchmarks/measure_dic_gain.py [--case undamaged] [--profile quick]
        [--subset 0]

Needs stages 00-03 of the case (the batch, or the notebooks). For each
sensor, tracks the GA-refined point through stage 03 (with the case's
compensations, ``--world field`` too) with trussnb's KLT and with IC-GN subset
matching (``--subset`` px; 0: the KLT ROI size), then compares each with the
true image motion (the true 3-D
displacement of the node projected through the true camera; evaluation):
the least-squares gain of tracked on true motion per sensor and axis, and
the error std. Prints the medians, the spread of the gains and the ratio of
the error stds measured in the same run. Also the time of each tracker.
"""
from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from trussnb.evaluate import truth
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.stages.track import track_case, tracking_settings


def _stats(d: np.ndarray, true: np.ndarray):
    gains = np.array([[d[:, k, a] @ true[:, k, a] / (true[:, k, a] @ true[:, k, a])
                       for a in range(2)] for k in range(d.shape[1])])
    err = np.nanstd(d - true, axis=0)
    return gains, err


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default="undamaged")
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--subset", type=int, default=0)
    ap.add_argument("--world", default="paper", choices=("paper", "field"))
    a = ap.parse_args()
    p = load_params(a.case, a.profile, world=a.world)
    folder = case_dir(a.case, a.profile, a.world)
    g = cv.open_dataset(case_file(folder, "ga_refinement"))
    sel = g.role.values == "sensor"
    nodes = g.node.values[sel]
    s = tracking_settings(p, int(g.attrs["image_width"]))
    subset = a.subset or s.roi_size
    true = truth.true_pixel_displacement(folder, p, nodes)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        klt = track_case(p, folder, progress=False, write=False)
    t_klt = time.perf_counter() - t0
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # the same stage 03 (the field world's compensations included), subsets for features
        dic = track_case(p, folder, progress=False, write=False, detector="DIC",
                         roi_size=subset)
    t_dic = time.perf_counter() - t0
    n = min(len(true), klt.sizes["time"], dic.sizes["time"])
    print(f"{a.case} ({a.profile}): 16 sensors, {n} frames; KLT ROI {s.roi_size} px, "
          f"window {s.win_size} px; DIC subset {subset} px")
    rows = {}
    for name, ds in (("KLT (ME, filtered)", klt), ("DIC (IC-GN, ZNSSD)", dic)):
        gains, err = _stats(ds.displacement_px.values[:n], true[:n])
        ok = np.isfinite(gains).all(1)
        rows[name] = err
        print(f"{name:<20} gain u median {np.nanmedian(gains[:, 0]):.3f} "
              f"[{np.nanmin(gains[ok, 0]):.3f}, {np.nanmax(gains[ok, 0]):.3f}], "
              f"v median {np.nanmedian(gains[:, 1]):.3f} "
              f"[{np.nanmin(gains[ok, 1]):.3f}, {np.nanmax(gains[ok, 1]):.3f}]; "
              f"error std u {np.nanmedian(err[:, 0]):.4f} px, v {np.nanmedian(err[:, 1]):.4f} px"
              f" (medians over {int(ok.sum())} sensors)")
    r = np.nanmedian(rows["DIC (IC-GN, ZNSSD)"] / rows["KLT (ME, filtered)"], axis=0)
    print(f"error std DIC / KLT, median over sensors: u {r[0]:.2f}, v {r[1]:.2f}")
    print(f"time: KLT {t_klt:.1f} s, DIC {t_dic:.1f} s (ratio {t_dic / t_klt:.1f})")


if __name__ == "__main__":
    main()

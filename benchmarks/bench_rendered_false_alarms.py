"""False alarms and interval coverage on rendered videos.

    .venv/bin/python benchmarks/bench_rendered_false_alarms.py [--seeds 10] [--report]
        [--first-seed N] [--profile quick] [--world field] [--duration 12] [--poses undamaged]

Renders the undamaged structure for ``--seeds`` seeds at three camera poses — the
undamaged case's and those of damage01 and damage05 (their Table 1 capture angles, the
structure undamaged) — runs stages 01–05 on each (each its own reference: its own
contact sensors and Eq. 10), and reports

* the coverage of each vertical mode's nominal 90 % frequency interval over every
  rendered record (the truth model's exact value; reported, not tested);
* the false-alarm rate of stage 06b's test: each seed's undamaged-pose record against
  the next seed's at the same pose, and against the same seed's records at the two
  other poses; with the frequencies alone (the default test) and with the shapes too.

By default the seeds are **tune** seeds (``seeds.role: tune``, case.seed 60_000 + k:
run seeds no other benchmark or batch draws): a choice made by looking at this
benchmark's output (such as ``detection.use_shapes``) is made on them. ``--report``
draws report seeds (``seeds.role: report``, case.seed 20_000 + k by default) for the
numbers one reports; no choice may be made on those. The quick profile's records are 2 s long (2 Welch segments): their intervals are
wide and the test has little power; they say whether it alarms without damage.
``--duration 12`` renders the video's own length (12 s) at the profile's frame size (the
quick profile's 640 × 360: a coarser camera than the full 1920 × 1080), and ``--poses``
keeps some of the three poses (the undamaged one alone: coverage and the same-pose pairs).
"""
from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from scipy import stats

from trussnb.evaluate.damage_study import truth_modes
from trussnb.io.params import load_params
from trussnb.method.detection import ModeSet, detect_change
from trussnb.model.prior import tested_modes

POSES = ("undamaged", "damage01", "damage05")
CAMERA_KEYS = ("yaw_deg", "pitch_deg", "roll_deg", "distance_m", "aim_dx_m", "aim_dz_m",
               "principal_dx_px", "principal_dy_px")


def _run(params, folder: Path):
    from trussnb.stages.calibrate import calibrate_case
    from trussnb.stages.convert import convert_case, geometry_optimisation
    from trussnb.stages.identify import identify_case
    from trussnb.stages.refine import refine_case
    from trussnb.stages.track import track_case, track_tutorial_ha
    from trussnb.synth.pbgm import generate_case

    generate_case(params, folder, jobs=1, progress=False)
    calibrate_case(params, folder)
    refine_case(params, folder, progress=False)
    track_case(params, folder, progress=False)
    track_tutorial_ha(params, folder)
    geometry_optimisation(params, folder, progress=False)
    convert_case(params, folder)
    return identify_case(params, folder)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--profile", default="quick", choices=("quick", "full"))
    ap.add_argument("--world", default="field", choices=("paper", "field"))
    ap.add_argument("--report", action="store_true",
                    help="report seeds (seeds.role report) instead of the default tune seeds")
    ap.add_argument("--first-seed", type=int, default=None,
                    help="case.seed of the first seed (default 60 000 for tune seeds, "
                         "20 000 for report seeds)")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="video.duration_s (default: the profile's)")
    ap.add_argument("--poses", nargs="+", default=list(POSES), choices=POSES,
                    help="camera poses rendered (the undamaged one is always kept)")
    a = ap.parse_args()
    role = "report" if a.report else "tune"
    first = a.first_seed if a.first_seed is not None else (20_000 if a.report else 60_000)
    poses = ["undamaged"] + [q for q in POSES[1:] if q in a.poses]
    exact = truth_modes(a.world, "undamaged").exact
    root = Path(tempfile.mkdtemp(prefix="trussnb-rendered-"))
    sets: dict = {}
    cover, run_seeds = [], []
    t0 = time.time()
    for k in range(a.seeds):
        for pose in poses:
            cam = load_params(pose, a.profile, world=a.world)
            over = {"case.seed": first + k, "seeds.role": role,
                    **{f"camera.{c}": cam[f"camera.{c}"] for c in CAMERA_KEYS}}
            if a.duration is not None:
                over["video.duration_s"] = float(a.duration)
            p = load_params("undamaged", a.profile, world=a.world, overrides=over)
            folder = root / f"seed{k}_{pose}" / "undamaged"
            run_seeds.append(p.seed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = _run(p, folder)
            r = m.isel(record=-1)
            cover.append([lo <= f <= hi for lo, hi, f in
                          zip(r.frequency_ci_low.values, r.frequency_ci_high.values, exact)])
            sets[(k, pose)] = ModeSet.from_modal_id(m)
        print(f"seed {k + 1}/{a.seeds}: {time.time() - t0:.0f} s", flush=True)
    cover = np.array(cover)
    length = f", {a.duration:g}-s videos" if a.duration is not None else ""
    print(f"\n== rendered {a.world} world, {a.profile} profile{length}, {a.seeds} seeds x "
          f"{len(poses)} poses; {role} seeds, run seeds {min(run_seeds)}-{max(run_seeds)} ==")
    print("coverage of the nominal 90 % frequency interval (reported, not tested):")
    for j in range(3):
        hits, n = int(cover[:, j].sum()), len(cover)
        print(f"  V{j + 1}: {hits}/{n} = {hits / n:.3f} (binomial p = "
              f"{stats.binomtest(hits, n, 0.9).pvalue:.3f})")
    use = tested_modes(float(load_params("undamaged", a.profile)["video.fps"]))
    for pose in poses:
        if pose == "undamaged":
            pairs = [((k, pose), (k + 1, pose)) for k in range(a.seeds - 1)]
        else:
            pairs = [((k, "undamaged"), (k, pose)) for k in range(a.seeds)]
        if not pairs:
            continue
        for shapes in (False, True):
            tests = [detect_change(sets[u], sets[d], use=use, use_shapes=shapes,
                                   alpha=float(load_params("undamaged", a.profile)
                                               ["detection.alpha"]))
                     for u, d in pairs]
            alarms = [t.detected for t in tests]
            label = "frequencies and shapes" if shapes else "frequencies alone"
            print(f"false alarms ({label}), undamaged pose against {pose}'s pose: "
                  f"{sum(alarms)}/{len(alarms)} = {np.mean(alarms):.3f}; largest tested z "
                  f"{max(np.nanmax(np.where(use, t.frequency_z, np.nan)) for t in tests):.2f}")
            for t in tests:
                if t.detected:
                    print(f"   an alarm: frequency z {np.round(t.frequency_z, 2)}, "
                          f"MAC deficits {np.round(t.mac_deficit, 4)} (p {np.round(t.mac_p, 4)})")


if __name__ == "__main__":
    main()

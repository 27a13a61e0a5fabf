"""How sure, is it damage, and where — over seeds of truth records.

    .venv/bin/python benchmarks/bench_damage.py --world paper --seeds 20
    .venv/bin/python benchmarks/bench_damage.py --world field --seeds 5 --lengths 12 60 600 --camera-noise 1.34e-4

Per seed: an undamaged truth record, a second undamaged one (the false alarms), two more
at +10 and −10 °C (steel: E −0.03 %/°C), and one of each of Table 1's ten damaged cases
(``trussnb.evaluate.damage_study``: modal superposition of the world's truth model —
the paper world's as-built FE, the field world's OpenSeesPy model — at 120 Hz). Every
record is identified by stage 05's estimator with its parametric bootstrap; the twin is
tuned (Eq. 13) on the first undamaged record and localises each damaged one.

Printed: the coverage of each vertical mode's nominal 90 % frequency interval over every
record (each its own case's exact value), with a two-sided binomial test; the false-alarm
rate (same temperature, ±10 °C); the detection rate per case with its true shift in
standard errors; the localisation's true-member rank (first, top 3) per case and length;
the time per localisation. Beside each localisation, its baseline: the same on every
tracked mode's shape changes (``min_shape_gap`` 0, the rule of
``trussnb.method.localisation.MIN_SHAPE_GAP`` off). ``--camera-noise`` adds the camera's
measured error as white noise per sensor — a simulation of the camera, not a rendered
video. By default the seeds are **tune** seeds (truth records 500_000 + 100 k: a choice
made by looking at this output is made on them); ``--report`` draws the report seeds'
range (10_000 + 100 k), on which no choice in the methods was made, for the numbers one
reports. Written:
``outputs/benchmarks/damage_<world>.nc`` and a figure of localisation against length.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import xarray as xr
from scipy import stats

from trussnb.evaluate.damage_study import (assess, damaged_cases, identify_record,
                                           truth_modes, truth_record, tuned_twin)
from trussnb.io.params import load_params, schema_defaults
from trussnb.io.paths import outputs_dir
from trussnb.method.detection import detect_change
from trussnb.method.localisation import localise_change
from trussnb.method.modal_basics import ModalIDError
from trussnb.model.prior import tested_modes
from trussnb.model.structure import build_truss

#: The frame rate the records are sampled at (the schema's video.fps, as identify_record).
FS = schema_defaults()["video.fps"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="paper", choices=("paper", "field"))
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--report", action="store_true",
                    help="report seeds (10 000 + 100 k) instead of the default tune seeds "
                         "(500 000 + 100 k)")
    ap.add_argument("--lengths", type=float, nargs="+", default=[12.0])
    ap.add_argument("--n-boot", type=int, default=100)
    ap.add_argument("--allowance", type=float, default=0.0,
                    help="detection.frequency_allowance: a relative fall not counted as "
                         "damage (0.0015: +-10 degC of steel)")
    ap.add_argument("--shapes", action="store_true",
                    help="test and localise on the shapes too (detection.use_shapes)")
    ap.add_argument("--camera-noise", type=float, default=0.0, metavar="M",
                    help="white noise std per sensor [m] (the camera's measured error)")
    ap.add_argument("--no-cross-frames", dest="cross_frames", action="store_false",
                    help="localise on Eq. 13's twin alone (the cross frames' factor, tuned "
                         "on V2's lateral-torsional neighbour, left at 1)")
    a = ap.parse_args()
    truss = build_truss()
    cases = damaged_cases()
    t0 = time.time()
    modes = {c: truth_modes(a.world, c) for c in ["undamaged", *cases]}
    print(f"truth models ({a.world}): {time.time() - t0:.0f} s")
    case_params = {c: load_params(c, "full") for c in cases}
    true_member = {c: truss.member_by_index(case_params[c]["damage.member"]) for c in cases}
    f_u = modes["undamaged"].exact
    L, S, C = len(a.lengths), a.seeds, len(cases)
    cover = np.zeros((L, S, C + 1, 3), bool)
    z_true = np.zeros((L, S, C, 3))
    detected = np.zeros((L, S, C), bool)
    fa = np.zeros((L, S, 3), bool)                # same temperature, +10, -10 degC
    rank = np.zeros((L, S, C), int)
    rank_all = np.zeros((L, S, C), int)           # baseline: every mode's shape changes
    red_est = np.zeros((L, S, C))
    red_in = np.zeros((L, S, C), bool)
    cf_factor = np.ones((L, S))
    t_loc = []
    failed: list = []
    done = np.zeros((L, S, C + 1), bool)        # records identified (the others failed)
    for il, T in enumerate(a.lengths):
        for s in range(S):
            seed = (10_000 if a.report else 500_000) + 100 * s
            kw = dict(noise_std_m=a.camera_noise)
            try:
                u, unc_u, others = identify_record(
                    truth_record(modes["undamaged"], T, seed, **kw), n_boot=a.n_boot,
                    seed=seed, return_others=True)
            except ModalIDError as exc:          # the estimator failed on this record
                failed.append((T, s, "undamaged", str(exc)))
                continue
            cover[il, s, 0] = [lo <= f <= hi for (lo, hi), f in
                               zip([x.frequency_ci for x in unc_u], f_u)]
            done[il, s, 0] = True
            dm, tuning = tuned_twin(u, others if a.cross_frames else None)
            cf_factor[il, s] = 1.0 if tuning is None else tuning.factor
            dm.screen()
            for j, temp in enumerate((0.0, 10.0, -10.0)):
                try:
                    u2, _ = identify_record(truth_record(modes["undamaged"], T,
                                                         seed + 50 + j, temperature_c=temp,
                                                         **kw),
                                            n_boot=a.n_boot, seed=seed + 50 + j)
                except ModalIDError as exc:
                    failed.append((T, s, f"undamaged {temp:+g} degC", str(exc)))
                    fa[il, s, j] = False
                    continue
                fa[il, s, j] = detect_change(u, u2, use=tested_modes(FS),
                                             alpha=schema_defaults()["detection.alpha"],
                                             frequency_allowance=a.allowance,
                                             use_shapes=a.shapes).detected
            for ic, c in enumerate(cases):
                try:
                    d, unc_d = identify_record(truth_record(modes[c], T, seed + 1 + ic, **kw),
                                               n_boot=a.n_boot, seed=seed + 1 + ic)
                except ModalIDError as exc:
                    failed.append((T, s, c, str(exc)))
                    continue
                ex = modes[c].exact
                cover[il, s, ic + 1] = [lo <= f <= hi for (lo, hi), f in
                                        zip([x.frequency_ci for x in unc_d], ex)]
                done[il, s, ic + 1] = True
                t1 = time.time()
                test, loc = assess(u, d, dm, allowance=a.allowance, use_shapes=a.shapes)
                t_loc.append(time.time() - t1)
                z_true[il, s, ic] = np.abs(ex / f_u - 1) / test.frequency_change_se
                detected[il, s, ic] = test.detected
                m = true_member[c]
                rank[il, s, ic] = loc.rank_of(m)
                rank_all[il, s, ic] = localise_change(
                    dm, test, tested_modes(FS), min_shape_gap=0.0,
                    level=schema_defaults()["localisation.level"],
                    n_refine=schema_defaults()["localisation.n_refine"]).rank_of(m)
                red_est[il, s, ic] = loc.reduction[0]
                red_in[il, s, ic] = (loc.interval[0] <= case_params[c]["damage.reduction"]
                                      <= loc.interval[1])
            print(f"T = {T:g} s, seed {s + 1}/{S}: {time.time() - t0:.0f} s", flush=True)
    noise = (f"camera noise model: white, {a.camera_noise:.3g} m per sensor"
             if a.camera_noise else "no camera noise (truth records)")
    print(f"\n== {a.world} world, {S} {'report' if a.report else 'tune'} seeds, {noise}, frequency allowance {a.allowance:g}, "
          f"{'frequencies and shapes' if a.shapes else 'frequencies alone'} ==")
    for il, T in enumerate(a.lengths):
        n = int(done[il].sum())
        print(f"\n-- record {T:g} s --")
        print(f"records the estimator failed on: {sum(f[0] == T for f in failed)} "
              f"(left out of every count below)")
        print("coverage of the nominal 90 % frequency interval (each record's own exact):")
        for k in range(3):
            hits = int(cover[il, :, :, k][done[il]].sum())
            p = stats.binomtest(hits, n, 0.9).pvalue
            print(f"  V{k + 1}: {hits}/{n} = {hits / n:.3f}  (binomial p = {p:.3f}"
                  f"{', rejected' if p < 0.05 else ''})")
        for j, name in enumerate(("same temperature", "+10 degC", "-10 degC")):
            ok = done[il, :, 0]
            print(f"false alarms, {name}: {int(fa[il, ok, j].sum())}/{int(ok.sum())} = "
                  f"{fa[il, ok, j].mean():.3f}")
        print(f"{'case':10s} {'member':>6s} {'max true/SE':>11s} {'detected':>9s} "
              f"{'first':>6s} {'top 3':>6s} {'reduction (true)':>17s} "
              f"{'first, all shapes':>17s}")
        for ic, c in enumerate(cases):
            p = case_params[c]
            rk = rank[il, :, ic]
            ok = done[il, :, ic + 1]
            rk = rk[ok]
            print(f"{c:10s} {p['damage.member']:6d} {np.median(z_true[il, ok, ic].max(1)):11.2f} "
                  f"{detected[il, ok, ic].mean():9.2f} {(rk == 1).mean():6.2f} "
                  f"{((rk >= 1) & (rk <= 3)).mean():6.2f}"
                  f" {np.median(red_est[il, ok, ic]):8.2f} ({p['damage.reduction']:.2f})"
                  f" {(rank_all[il, ok, ic] == 1).mean():17.2f}")
        okd = done[il, :, 1:]
        first = np.array([(rank[il, okd[:, i], i] == 1).mean() for i in range(C)])
        top3 = np.array([((rank[il, okd[:, i], i] >= 1) & (rank[il, okd[:, i], i] <= 3)).mean()
                         for i in range(C)])
        print(f"the cross frames' factor: median {np.median(cf_factor[il]):.3f} "
              f"(range {cf_factor[il].min():.3f}-{cf_factor[il].max():.3f})"
              f"{'' if a.cross_frames else ', not tuned'}")
        print(f"cases with the true member first in most seeds: {int((first > 0.5).sum())} of "
              f"{C}; in the top 3: {int((top3 > 0.5).sum())} of {C}")
        ra = rank_all[il]
        first_all = np.array([(ra[okd[:, i], i] == 1).mean() for i in range(C)])
        top3_all = np.array([((ra[okd[:, i], i] >= 1) & (ra[okd[:, i], i] <= 3)).mean()
                             for i in range(C)])
        print(f"  baseline, every mode's shape changes: first {int((first_all > 0.5).sum())} of "
              f"{C}, top 3 {int((top3_all > 0.5).sum())} of {C}; share of case-seeds first "
              f"{(rank[il][okd] == 1).mean():.2f} against {(ra[okd] == 1).mean():.2f}")
    print(f"\nlocalisation: median {np.median(t_loc):.2f} s per case after the twin's "
          f"screen (160 members x 96 reductions)")
    out = outputs_dir() / "benchmarks"
    out.mkdir(parents=True, exist_ok=True)
    ds = xr.Dataset({"coverage": (("length", "seed", "case", "mode"), cover),
                     "true_over_se": (("length", "seed", "damaged", "mode"), z_true),
                     "detected": (("length", "seed", "damaged"), detected),
                     "false_alarm": (("length", "seed", "temperature"), fa),
                     "rank": (("length", "seed", "damaged"), rank),
                     "rank_all_shapes": (("length", "seed", "damaged"), rank_all),
                     "reduction": (("length", "seed", "damaged"), red_est),
                     "reduction_covered": (("length", "seed", "damaged"), red_in),
                     "identified": (("length", "seed", "case"), done),
                     "cross_frame_factor": (("length", "seed"), cf_factor)},
                    coords={"length": a.lengths, "case": ["undamaged", *cases],
                            "damaged": cases, "temperature": [0.0, 10.0, -10.0]},
                    attrs={"world": a.world, "noise": noise, "n_boot": a.n_boot})
    path = out / (f"damage_{a.world}{'_allowance' if a.allowance else ''}"
                  f"{'_shapes' if a.shapes else ''}{'' if a.cross_frames else '_eq13'}.nc")
    ds.to_netcdf(path)
    if L > 1:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.6))
        ax.plot(a.lengths, [(rank[il] == 1).mean() for il in range(L)], "o-", label="first")
        ax.plot(a.lengths, [((rank[il] >= 1) & (rank[il] <= 3)).mean() for il in range(L)],
                "s--", label="top 3")
        ax.plot(a.lengths, [(rank_all[il] == 1).mean() for il in range(L)], "o-", color="0.6",
                label="first, every mode's shape changes (baseline)")
        ax.plot(a.lengths, [((rank_all[il] >= 1) & (rank_all[il] <= 3)).mean()
                            for il in range(L)], "s--", color="0.6",
                label="top 3, every mode's shape changes")
        ax.set_xscale("log")
        ax.set_xlabel("record length [s]")
        ax.set_ylabel("share of case-seeds")
        ax.set_ylim(0, 1.02)
        ax.set_title(f"localisation, {a.world} world ({noise})", fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
        fig.tight_layout()
        fig.savefig(out / f"localisation_vs_length_{a.world}"
                          f"{'' if a.cross_frames else '_eq13'}.png", dpi=120)
    print(f"written: {path}")


if __name__ == "__main__":
    main()

"""The localisation's limit: each damaged case from its exact modal changes, with a
record's uncertainty.

    .venv/bin/python benchmarks/bench_localisation_limit.py [--world field] [--length 600]
        [--camera-noise 1.34e-4] [--n-boot 30]

The observations are the truth model's exact modes (undamaged and damaged: an endless
record, no estimation error); their standard errors are those of one ``--length``-second
record's bootstrap (``trussnb.evaluate.damage_study``, the camera's noise model added).
The twin is tuned (Eq. 13) on the exact undamaged modes. So a miss here is not noise: it
is either **indistinguishable** (the truth model's own changes with the twin's first
member's loss are, to first order, within χ²₁(0.9) of the true member's: their whitened
sensitivities are collinear, no twin could tell them apart) or **model-form** (the truth
tells them apart, the twin's sensitivities differ from the truth's). Printed per case:
the rank, the twin's first member, J of the first and of the true member, the number of
observations, the truth's separation and cosine of the two members, and the twin's misfit
of the true member at the true reduction. By default the record's seed is 500 000 and the
random damages' generator seed 500 (tune seeds: choices are made on them); ``--report``
uses 10 000 for both (the report range; no choice was made on it).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from trussnb.evaluate.damage_study import (CHI2_1_90, damaged_cases, exact_mode_set,
                                           exact_others, identify_record, localisation_limit,
                                           truth_modes, truth_record, tuned_twin)
from trussnb.io.params import load_params
from trussnb.method.localisation import MIN_SHAPE_GAP
from trussnb.model.structure import build_truss


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="field", choices=("paper", "field"))
    ap.add_argument("--length", type=float, default=600.0, help="record length [s] whose "
                    "standard errors the exact changes carry")
    ap.add_argument("--camera-noise", type=float, default=1.34e-4, metavar="M",
                    help="white noise std per sensor [m] (the camera's noise model)")
    ap.add_argument("--n-boot", type=int, default=30)
    ap.add_argument("--no-cross-frames", dest="cross_frames", action="store_false",
                    help="the twin of Eq. 13 alone (the cross frames' factor not tuned)")
    ap.add_argument("--random", type=int, default=0, metavar="N",
                    help="also N single-member damages drawn at random (--draw-seed): "
                         "captured members, reductions 0.3-0.7 (no choice looked at them)")
    ap.add_argument("--min-shape-gap", type=float, default=MIN_SHAPE_GAP, metavar="G",
                    help="leave out the shape changes of a mode whose twin has a neighbour "
                         "within G (0: every mode's shapes, the rule's baseline)")
    ap.add_argument("--draw-seed", type=int, default=None,
                    help="generator seed of the random damages (default 500, a tune seed; "
                         "with --report 10 000; report range: >= 10 000)")
    ap.add_argument("--report", action="store_true",
                    help="report seeds: the random damages drawn from 10 000 (tune: 500)")
    a = ap.parse_args()
    record_seed = 10_000 if a.report else 500_000
    if a.draw_seed is None:
        a.draw_seed = 10_000 if a.report else 500
    print(f"{'report' if a.report else 'tune'} seeds: record {record_seed}, "
          f"random damages {a.draw_seed}")
    t0 = time.time()
    truss = build_truss()
    tu = truth_modes(a.world, "undamaged")
    rec, _ = identify_record(truth_record(tu, a.length, record_seed, noise_std_m=a.camera_noise),
                             n_boot=a.n_boot, seed=record_seed)
    u = exact_mode_set(tu, rec)
    dm, tuning = tuned_twin(u, exact_others(tu) if a.cross_frames else None)
    dm.screen()
    cf = 1.0 if tuning is None else tuning.factor
    print(f"the twin: Eq. 13's E, G, rho; the cross frames' factor {cf:.3f}"
          f"{'' if a.cross_frames else ' (not tuned: --no-cross-frames)'}")
    print(f"shape changes in J: the modes whose twin has no neighbour within "
          f"{a.min_shape_gap:g} (twin's nearest modes {np.round(dm.neighbour_gap, 3)})")
    print(f"twin and the {a.length:g}-s record's bootstrap: {time.time() - t0:.0f} s")
    print(f"\n== {a.world} world, exact changes, standard errors of a {a.length:g}-s record "
          f"(camera noise model {a.camera_noise:.3g} m; a simulation, not a video) ==")
    print(f"{'case':9s} {'member':>6s} {'rank':>4s} {'twin 1st':>8s} {'J 1st':>7s} "
          f"{'J true':>7s} {'n_obs':>5s} {'truth sep.':>10s} {'cos':>6s} {'twin misfit':>11s}"
          f"  verdict")
    verdicts = []
    rng = np.random.default_rng(a.draw_seed)
    drawn = [(int(rng.integers(1, 30)), float(np.round(rng.uniform(0.3, 0.7), 2)))
             for _ in range(a.random)]
    scenarios = [(c, None) for c in damaged_cases()] + [
        (f"random{k + 1:02d}", d) for k, d in enumerate(drawn)]
    for c, damage in scenarios:
        lim = localisation_limit(a.world, c if damage is None else "undamaged", u, rec, dm,
                                 damage=damage, min_shape_gap=a.min_shape_gap)
        p = (load_params(c, "full") if damage is None
             else {"damage.member": damage[0], "damage.reduction": damage[1]})
        if damage is not None and len(verdicts) == 10:
            print(f"-- {a.random} damages at random (member, reduction; generator seed "
                  f"{a.draw_seed}) --")
        first = truss.members[lim.best]
        name = f"#{first.index}" if first.index else f"({first.i}-{first.j})"
        verdicts.append(lim.verdict)
        print(f"{c:9s} {p['damage.member']:6d} {lim.rank:4d} {name:>8s} "
              f"{lim.objective_best:7.1f} {lim.objective_true:7.1f} {lim.n_obs:5d} "
              f"{lim.truth_separation:10.2f} {lim.cosine_truth:6.3f} {lim.twin_misfit:11.1f}"
              f"  {lim.verdict}", flush=True)
    for name, part in (("Table 1's cases", verdicts[:10]), ("the random ones", verdicts[10:])):
        if part:
            print(f"\n{name}: found {part.count('found')} of {len(part)}; indistinguishable "
                  f"(separation < {CHI2_1_90:.2f}) {part.count('indistinguishable')}; "
                  f"model-form {part.count('model-form')}")
    print(f"{time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()

"""Choose the automatic mode-detection criterion on synthetic tune records.

    .venv/bin/python benchmarks/tune_mode_detection.py [--records 200] [--check 100]

Random cases (:func:`trussnb.synth.oma_records.random_modal_case`: 8 channels,
6 modes in 1-20 Hz at least 3 lines apart, damping 0.5-3 %, random shapes,
modes within 30 dB, noise 1-20 %), 100 Hz, 2-10 min records, Welch 1024.
Tune seeds 0 … records-1 choose the criterion; check seeds 10_000 … give its
score on records the choice never saw.

A true mode counts as found when a detected mode lies within 1.5 lines or
ζf (half the half-power band) of it and their shapes have MAC ≥ 0.9; a detected mode that matches no true mode is
a false one. The choice maximises F1 (ties: the larger prominence). Prints the
grid (recall, precision, F1) and the choice, which
:data:`trussnb.method.mode_detection.DETECTION` holds.
"""
from __future__ import annotations

import argparse
import warnings

import numpy as np

from trussnb.method.modal_id import mac, svd_spectrum
from trussnb.method.mode_detection import DETECTION, detect_modes
from trussnb.synth.oma_records import modal_record, random_modal_case

FS, NPERSEG = 100.0, 1024
PROMINENCE = (3.0, 6.0, 10.0, 15.0)
COHERENCE = (0.8, 0.9, 0.95, 0.98)


def _spectra(seeds):
    for s in seeds:
        rng = np.random.default_rng(s)
        case = random_modal_case(rng, fs=FS, nperseg=NPERSEG)
        n = int(rng.uniform(120, 600) * FS)
        f, S, U, _ = svd_spectrum(modal_record(case, FS, n, seed=s + 7), FS, nperseg=NPERSEG)
        yield case, f, S, U


def _score(case, f, modes) -> tuple[int, int, int]:
    """(true modes found, true modes, false detections)."""
    df = f[1] - f[0]
    used, found = set(), 0
    for fr, z, phi in zip(case.frequencies, case.damping, case.shapes):
        tol = max(1.5 * df, z * fr)          # a heavily damped peak's line scatters
        hit = [i for i, m in enumerate(modes) if i not in used
               and abs(m.frequency - fr) <= tol and mac(m.shape, phi) >= 0.9]
        if hit:
            used.add(hit[0])
            found += 1
    return found, len(case.frequencies), len(modes) - len(used)


def evaluate(seeds, grid):
    tot = {g: np.zeros(3) for g in grid}
    for case, f, S, U in _spectra(seeds):
        for g in grid:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                modes = detect_modes(f, S, U, prominence_db=g[0], coherence=g[1], warn=False)
            tot[g] += _score(case, f, modes)
    out = {}
    for g, (found, true, false) in tot.items():
        recall = found / true
        precision = found / max(found + false, 1)
        out[g] = (recall, precision, 2 * recall * precision / max(recall + precision, 1e-12))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=200)
    ap.add_argument("--check", type=int, default=100)
    a = ap.parse_args()
    grid = [(p, c) for p in PROMINENCE for c in COHERENCE]
    res = evaluate(range(a.records), grid)
    print(f"tune seeds 0..{a.records - 1}: recall / precision / F1")
    print("prominence [dB] | " + " | ".join(f"coherence {c}" for c in COHERENCE))
    for p in PROMINENCE:
        print(f"{p:15.1f} | " + " | ".join("{:.3f} / {:.3f} / {:.3f}".format(*res[p, c])
                                           for c in COHERENCE))
    best = max(grid, key=lambda g: (round(res[g][2], 3), g[0]))
    print(f"choice (max F1, ties: larger prominence): prominence {best[0]} dB, "
          f"coherence {best[1]}; trussnb.method.mode_detection.DETECTION holds "
          f"{DETECTION['prominence_db']} dB, {DETECTION['coherence']}")
    chk = evaluate(range(10_000, 10_000 + a.check), [best])[best]
    print(f"check seeds 10000..{10_000 + a.check - 1} (never used to choose): recall "
          f"{chk[0]:.3f}, precision {chk[1]:.3f}, F1 {chk[2]:.3f}")


if __name__ == "__main__":
    main()

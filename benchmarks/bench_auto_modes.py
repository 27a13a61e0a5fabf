"""Benchmark: modes without bands against pyOMA2's FDD and FSDD, and over report seeds.

    .venv/bin/python benchmarks/bench_auto_modes.py [--repeat 7] [--seed 500]
                                                    [--report-seeds 500-509]

One record: 8 channels × 13,000 samples at 100 Hz (130 s) of a deck with six
modes, a close pair 1.5 lines apart among them
(:func:`trussnb.synth.oma_records.close_pair_deck`), Welch 1024 with 50 % overlap
for all.

- trussnb: ``identify_modes(y, fs, nperseg=1024)`` — no bands, no prior: CSD,
  SVD, detection, EFDD of every mode found;
- pyOMA2 FDD and FSDD (``SingleSetup``, ``method_SD="per"``, ``nxseg=1024``,
  ``pov=0.5``): their ``run`` (CSD, SVD) and ``mpe`` at given frequencies —
  pyOMA2 does not find the peaks itself, so it is handed the true
  frequencies (an advantage trussnb does not have); FSDD with ``npmax=10`` (its
  default 20 needs more correlation peaks than 130 s at 2 Hz give).

Prints each method's frequencies and MAC against the exact modes, then the
median time of one identification over ``--repeat`` runs and the ratios,
measured in this run. Target: trussnb ≤ 0.3 s and not slower than pyOMA2's
FDD + FSDD.

Then, over the report seeds (``--report-seeds``, default 500–509; the seeds 1–10
of this deck and the random cases 1000–1019 were the only ones used to choose
:data:`trussnb.method.modal_id._ssi.CLUSTERING`), ``identify_modes(y, fs,
nperseg=1024)`` with ``method="robust"`` (FDD + EFDD) and ``method="ssi"``:

- the close pair found as two modes: a distinct reported mode within 0.5 % of
  each of its two frequencies (target: ≥ 9 of 10 seeds with SSI);
- modes reported below 2 spectral lines (2 fs / 1024; target: none);
- per exact mode, the seeds whose matched estimate (``ModeEstimate.frequency`` /
  ``.damping``: SSI's with ``"ssi"``, EFDD's otherwise) lies within 0.3 % in
  frequency and within 20 % in damping, beside the mode's damping time in the
  record, T / τ = 2π ζ f T (τ = 1 / (ζ ω), the decay time constant), and ζ f T
  (the record over 1 / (ζ f)); the target applies to modes with ≥ 10 of them.
"""
from __future__ import annotations

import argparse
import logging
import statistics
import time
import warnings

import numpy as np

from trussnb.method.modal_id import identify_modes, mac
from trussnb.synth.oma_records import close_pair_deck, modal_record

FS, NPERSEG, N = 100.0, 1024, 13_000


def _case():
    return close_pair_deck(FS, NPERSEG)


def _median_time(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--seed", type=int, default=500)
    ap.add_argument("--report-seeds", default="500-509",
                    help="first-last, or a comma list; never the tune seeds 1-10")
    a = ap.parse_args()
    logging.disable(logging.WARNING)
    warnings.simplefilter("ignore")
    case = _case()
    y = modal_record(case, FS, N, seed=a.seed)
    order = np.argsort(case.frequencies)
    f_true, phi_true = case.frequencies[order], case.shapes[order]

    t_ours, modes = _median_time(lambda: identify_modes(y, FS, nperseg=NPERSEG), a.repeat)
    t_ssi, _ = _median_time(lambda: identify_modes(y, FS, nperseg=NPERSEG, method="ssi"),
                            a.repeat)

    from pyoma2.algorithms.fdd import FDD, FSDD
    from pyoma2.setup.single import SingleSetup

    def pyoma(cls, **mpe):
        ss = SingleSetup(y, fs=FS)
        alg = cls(name="a", nxseg=NPERSEG, method_SD="per", pov=0.5)
        ss.add_algorithms(alg)
        ss.run_all()
        ss.mpe("a", sel_freq=list(f_true), **mpe)
        return ss["a"].result

    t_fdd, r_fdd = _median_time(lambda: pyoma(FDD, DF=0.1), a.repeat)
    t_fsdd, r_fsdd = _median_time(lambda: pyoma(FSDD, DF1=0.1, DF2=1.0, MAClim=0.85, npmax=10),
                                  a.repeat)

    print(f"record: 8 channels x {N} samples, {FS:g} Hz, Welch {NPERSEG}; "
          f"{len(modes)} modes found by trussnb (no bands, no prior)")
    print("exact [Hz] | trussnb EFDD [Hz] (err %, MAC) | pyOMA2 FDD (err %, MAC) | "
          "pyOMA2 FSDD (err %, MAC)")
    for i, (fr, phi) in enumerate(zip(f_true, phi_true)):
        m = min(modes, key=lambda m: abs(m.frequency_efdd - fr)) if modes else None
        row = [f"{fr:.3f}"]
        if m is not None:
            row.append(f"{m.frequency_efdd:.3f} ({100 * (m.frequency_efdd / fr - 1):+.2f}, "
                       f"{mac(m.shape, phi):.3f})")
        for r in (r_fdd, r_fsdd):
            row.append(f"{r.Fn[i]:.3f} ({100 * (r.Fn[i] / fr - 1):+.2f}, "
                       f"{mac(r.Phi[:, i], phi):.3f})")
        print(" | ".join(row))
    both = t_fdd + t_fsdd
    print(f"median of {a.repeat}: trussnb {t_ours:.3f} s (target <= 0.3 s), pyOMA2 FDD "
          f"{t_fdd:.3f} s, FSDD {t_fsdd:.3f} s, FDD + FSDD {both:.3f} s; ratio trussnb / "
          f"(FDD + FSDD) {t_ours / both:.2f}, trussnb / FSDD {t_ours / t_fsdd:.2f}; "
          f"trussnb method='ssi' (SSI-cov + EFDD cross-check) {t_ssi:.3f} s")
    _report(case, _seeds(a.report_seeds))


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = (int(x) for x in text.split("-"))
        return list(range(lo, hi + 1))
    return [int(x) for x in text.split(",")]


def _report(case, seeds) -> None:
    """The close pair, the lines below 2, and each mode's accuracy over the seeds."""
    order = np.argsort(case.frequencies)
    f_true, z_true = case.frequencies[order], case.damping[order]
    pair = f_true[:2]                                 # 2.0 and 2.0 + 1.5 lines
    T, df = N / FS, FS / NPERSEG
    print(f"\nreport seeds {seeds[0]}..{seeds[-1]} ({len(seeds)}), {T:g} s each:")
    for method in ("robust", "ssi"):
        n_pair, low, extra = 0, 0, 0
        ok_f = np.zeros(len(f_true), int)
        ok_z = np.zeros(len(f_true), int)
        err_f = [[] for _ in f_true]
        err_z = [[] for _ in f_true]
        for seed in seeds:
            y = modal_record(case, FS, N, seed=seed)
            ms = identify_modes(y, FS, nperseg=NPERSEG, method=method)
            fr = np.array([m.frequency for m in ms])
            zr = np.array([m.damping for m in ms])
            low += int(np.sum(fr < 2 * df))
            hit = [int(np.argmin(np.abs(fr - f))) if len(fr) else -1 for f in pair]
            n_pair += int(len(set(hit)) == 2 and all(
                abs(fr[j] / f - 1) <= 0.005 for j, f in zip(hit, pair)))
            used = set()
            for i, (f0, z0) in enumerate(zip(f_true, z_true)):
                if not len(fr):
                    continue
                j = int(np.argmin(np.abs(fr - f0)))
                if abs(fr[j] / f0 - 1) > 0.02 or j in used:
                    continue
                used.add(j)
                err_f[i].append(fr[j] / f0 - 1)
                err_z[i].append(zr[j] / z0 - 1)
                ok_f[i] += abs(fr[j] / f0 - 1) <= 0.003
                ok_z[i] += bool(abs(zr[j] / z0 - 1) <= 0.2)
            extra += len(fr) - len(used)
        print(f"method={method!r}: close pair as two modes on {n_pair} of {len(seeds)} "
              f"seeds; modes below 2 lines: {low}; modes matching no exact one: {extra}")
        print("  exact [Hz] | T/tau | zeta f T | found | f within 0.3 % | zeta within "
              "20 % | rms f err % | rms zeta err %")
        for i, (f0, z0) in enumerate(zip(f_true, z_true)):
            e_f, e_z = np.array(err_f[i]), np.array(err_z[i])
            print(f"  {f0:.3f} | {2 * np.pi * z0 * f0 * T:.1f} | {z0 * f0 * T:.1f} | "
                  f"{len(e_f)} | {ok_f[i]} | {ok_z[i]} | {_rms(e_f)} | {_rms(e_z)}")


def _rms(e) -> str:
    """The rms of relative errors, in %."""
    return f"{100 * np.sqrt(np.mean(np.square(e))):.2f}" if len(e) else "-"


if __name__ == "__main__":
    main()

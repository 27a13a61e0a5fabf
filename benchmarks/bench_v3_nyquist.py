"""V3 near the Nyquist frequency with SSI-cov: the pair split, its errors, V3's coverage.

    .venv/bin/python benchmarks/bench_v3_nyquist.py --report --seeds 20 --lengths 12 60
    .venv/bin/python benchmarks/bench_v3_nyquist.py --report --coverage 60 --n-boot 25

The paper world's truth records of the undamaged truss (``trussnb.evaluate.damage_study``:
modal superposition of the as-built FE's twelve modes below 60 Hz, 16 vertical sensors,
120 Hz, no camera noise). V3 is at 57.44 Hz, beside a mode at 59.98 Hz whose vertical
shape at the sensors is nearly V3's (MAC 0.996): within 0.02 Hz of the Nyquist frequency,
its discrete poles come out of SSI as negative real eigenvalues
(``trussnb.method.modal_id._ssi``, step 4).

Split study (per length and block rows, the default Toeplitz size and stage 05's
``SPEC_SSI``): ``ssi_cov`` on the whole band; the pair split when a mode lies within
2 % of 57.44 Hz and another within 1 % of 59.98 Hz; the frequency and damping errors of
each, the share of the 59.98-Hz mode's poles that are negative real ones; and stage 05's
V3 estimate (``identify_modes`` with the FE prior's bands, ``method="ssi"``).

Coverage study (``--coverage N``): N records of 12 s, each identified by stage 05's
estimator (``Estimator.of_record(..., "ssi", ..., spec_truss=True)``) with its
parametric bootstrap (``--n-boot``); the nominal 90 % interval of each vertical mode
against the truth's exact frequency, with the two-sided binomial test of
``benchmarks/bench_damage.py``. ``--method robust`` runs the default estimator instead.

Seeds as ``bench_damage.py``: tune seeds 500 000 + 100 k by default (the block rows were
chosen on them), ``--report`` the report seeds 10 000 + 100 k.
"""
from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from scipy import stats

from trussnb.evaluate.damage_study import truth_modes, truth_record
from trussnb.io.params import schema_defaults
from trussnb.method.modal_id import identify_modes, ssi_cov
from trussnb.method.uncertainty import bootstrap_modes, other_modes
from trussnb.model.prior import fe_prior
from trussnb.stages.identify import SPEC_SSI, Estimator

FS, NPERSEG = 120.0, 512


def _rms(e) -> float:
    return float(100 * np.sqrt(np.mean(np.square(e)))) if len(e) else float("nan")


def split_study(truth, seeds, lengths, rms_m) -> None:
    """The pair split and the errors, per length and block rows."""
    f3, f4 = truth.frequency[10], truth.frequency[11]
    z3, z4 = truth.damping[10], truth.damping[11]
    _, bands, refs = fe_prior(FS)
    for T in lengths:
        ys = [truth_record(truth, T, s, fs=FS, rms_m=rms_m) for s in seeds]
        for rows in (None, SPEC_SSI["block_rows"]):
            t0 = time.perf_counter()
            split, e3, d3, e4, d4, nyq, stage = 0, [], [], [], [], [], []
            for y in ys:
                r = ssi_cov(y, FS, f_range=(2 * FS / NPERSEG, FS / 2), block_rows=rows)
                a = [m for m in r.modes if abs(m.frequency / f3 - 1) < 0.02]
                b = [m for m in r.modes if abs(m.frequency / f4 - 1) < 0.01]
                split += bool(a) and bool(b)
                if a:
                    e3.append(a[0].frequency / f3 - 1)
                    d3.append(a[0].damping / z3 - 1)
                if b:
                    e4.append(b[0].frequency / f4 - 1)
                    d4.append(b[0].damping / z4 - 1)
                    p = r.poles
                    fd = p.frequency[b[0].members] * np.sqrt(1 - p.damping[b[0].members] ** 2)
                    nyq.append(np.mean(np.isclose(fd, FS / 2, rtol=1e-9)))
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    v3 = identify_modes(y, FS, bands, nperseg=NPERSEG, reference_shapes=refs,
                                        method="ssi",
                                        ssi=None if rows is None else {"block_rows": rows})[2]
                stage.append(v3.frequency_ssi / f3 - 1)
            st = np.array(stage)
            fin = st[np.isfinite(st)]
            n = len(ys)
            print(f"T = {T:g} s, block rows {'default' if rows is None else rows}: pair split "
                  f"{split}/{n}; 57.44 Hz found {len(e3)}/{n} (f err mean "
                  f"{100 * np.mean(e3) if e3 else np.nan:+.2f} %, rms {_rms(e3):.2f} %, zeta "
                  f"err median {100 * np.median(d3) if d3 else np.nan:+.0f} %); 59.98 Hz found "
                  f"{len(e4)}/{n} (f err rms {_rms(e4):.3f} %, zeta err median "
                  f"{100 * np.median(d4) if d4 else np.nan:+.0f} %, its poles negative real "
                  f"{np.mean(nyq) if nyq else np.nan:.2f}); stage 05's V3 SSI estimate "
                  f"{len(fin)}/{n}, within 0.5 % {int(np.sum(np.abs(fin) <= 0.005))}, rms "
                  f"{_rms(fin):.2f} %; {(time.perf_counter() - t0) / n:.2f} s a record",
                  flush=True)


def coverage_study(truth, seeds, method, n_boot, rms_m) -> None:
    """Stage 05's intervals on 12-s records against the exact frequencies."""
    est = Estimator.of_record(FS, NPERSEG, method, ("z",), np.ones(16, bool), True)
    level = schema_defaults()["modal.ci_level"]
    cover = np.zeros((len(seeds), 3), bool)
    by_ssi = np.zeros((len(seeds), 3), bool)
    t0 = time.perf_counter()
    for i, s in enumerate(seeds):
        y = truth_record(truth, 12.0, s, fs=FS, rms_m=rms_m)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            modes = est.identify(y)
            oth = other_modes(y, FS, modes, nperseg=NPERSEG, ssi=est.others_ssi)
            u = bootstrap_modes(y, FS, modes, est.identify, n_boot=n_boot, level=level,
                                nperseg=NPERSEG, seed=s, others=oth)
        cover[i] = [lo <= f <= hi for (lo, hi), f in
                    zip([x.frequency_ci for x in u], truth.exact)]
        by_ssi[i] = [np.isfinite(m.frequency_ssi) for m in modes]
    n = len(seeds)
    print(f"method {method!r}, {n} records of 12 s, {n_boot} bootstrap records each, "
          f"nominal {level:.0%}: {(time.perf_counter() - t0) / n:.1f} s a record")
    for k in range(3):
        h = int(cover[:, k].sum())
        p = stats.binomtest(h, n, level).pvalue
        s = by_ssi[:, k]
        print(f"  V{k + 1}: {h}/{n} = {h / n:.3f} (binomial p = {p:.3f}"
              f"{', rejected' if p < 0.05 else ''}); its estimate SSI's in {int(s.sum())}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--report", action="store_true",
                    help="report seeds (10 000 + 100 k) instead of the tune seeds "
                         "(500 000 + 100 k)")
    ap.add_argument("--lengths", type=float, nargs="+", default=[12.0, 60.0])
    ap.add_argument("--coverage", type=int, default=0, metavar="N",
                    help="the coverage study on N records of 12 s instead")
    ap.add_argument("--n-boot", type=int, default=25)
    ap.add_argument("--method", default="ssi", choices=("ssi", "robust"))
    a = ap.parse_args()
    truth = truth_modes("paper", "undamaged")
    rms_m = schema_defaults()["excitation.rms_vertical_m"]
    base = 10_000 if a.report else 500_000
    n = a.coverage or a.seeds
    seeds = [base + 100 * k for k in range(n)]
    print(f"{'report' if a.report else 'tune'} seeds {seeds[0]} + 100 k, k < {n}")
    if a.coverage:
        coverage_study(truth, seeds, a.method, a.n_boot, rms_m)
    else:
        split_study(truth, seeds, a.lengths, rms_m)


if __name__ == "__main__":
    main()

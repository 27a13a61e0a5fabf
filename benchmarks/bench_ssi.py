"""Benchmark: trussnb's SSI-cov beside pyOMA2's SSIcov, on one record.

    .venv/bin/python benchmarks/bench_ssi.py [--repeat 7] [--seed 500] [--clustering]

The record of ``bench_auto_modes.py``: 8 channels × 13,000 samples at 100 Hz (130 s)
of a deck with six modes, a close pair 1.5 lines (of a 1024-sample Welch spectrum)
apart among them. The same Toeplitz size and orders for both: 32 block rows (the
default of :func:`trussnb.method.modal_id.ssi_poles` for this record), orders up
to 80.

- trussnb: ``ssi_cov(y, fs, f_range=(2 fs / 1024, fs / 2))`` — correlations,
  Toeplitz, SVD, poles of every even order, stabilisation, physical filter and
  the automatic clustering into modes;
- pyOMA2 1.4.3: ``SSI(method="cov_R", br=32, ordmax=80, step=2)`` on a
  ``SingleSetup`` — its ``run`` (Hankel, SVD, poles, hard and soft criteria: the
  stabilisation diagram without modes); with ``--clustering`` also its automatic
  clustering ``Clustering(quick="hier_avg")`` once (about 6 s), for its modes.

Prints each method's frequencies and damping against the exact modes, then the
median time of ``--repeat`` runs and the ratio, measured in this run. Target:
trussnb ≤ 1 s.
"""
from __future__ import annotations

import argparse
import logging
import statistics
import time
import warnings

import numpy as np

from trussnb.method.modal_id import ssi_cov
from trussnb.synth.oma_records import close_pair_deck, modal_record

FS, NPERSEG, N, BR, ORDMAX = 100.0, 1024, 13_000, 32, 80


def _case():
    return close_pair_deck(FS, NPERSEG)


def _median_time(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def _row(f_true, z_true, fn, xi):
    """'f (err %), zeta %' of the estimate nearest each exact mode (within 3 %)."""
    cells = []
    for f0, z0 in zip(f_true, z_true):
        j = int(np.argmin(np.abs(fn - f0))) if len(fn) else None
        if j is None or abs(fn[j] / f0 - 1) > 0.03:
            cells.append("-")
            continue
        cells.append(f"{fn[j]:.3f} ({100 * (fn[j] / f0 - 1):+.2f}), {100 * xi[j]:.2f} %")
    return cells


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--seed", type=int, default=500)
    ap.add_argument("--clustering", action="store_true",
                    help="also run pyOMA2's automatic clustering (hier_avg) once")
    a = ap.parse_args()
    logging.disable(logging.WARNING)
    warnings.simplefilter("ignore")
    case = _case()
    y = modal_record(case, FS, N, seed=a.seed)
    order = np.argsort(case.frequencies)
    f_true, z_true = case.frequencies[order], case.damping[order]

    ours = lambda: ssi_cov(y, FS, block_rows=BR, max_order=ORDMAX,   # noqa: E731
                           f_range=(2 * FS / NPERSEG, FS / 2))
    ours()                                                 # imports, first-call costs
    t_ours, res = _median_time(ours, a.repeat)

    import tqdm

    from pyoma2.algorithms.ssi import SSI
    from pyoma2.setup.single import SingleSetup

    def pyoma():
        ss = SingleSetup(y, fs=FS)
        alg = SSI(name="s", br=BR, ordmax=ORDMAX, step=2, method="cov_R", calc_unc=False)
        ss.add_algorithms(alg)
        ss.run_all()
        return alg

    class _Quiet(tqdm.tqdm):                                # pyOMA2's progress bars
        def __init__(self, *args, **kw):
            super().__init__(*args, **{**kw, "disable": True})
    import pyoma2.algorithms.ssi as _alg_mod
    import pyoma2.functions.ssi as _fun_mod
    for mod in (_alg_mod, _fun_mod):
        if hasattr(mod, "trange"):
            mod.trange = lambda *args, **kw: range(*args)
        if hasattr(mod, "tqdm"):
            mod.tqdm = _Quiet
    pyoma()
    t_py, alg = _median_time(pyoma, a.repeat)
    r = alg.result
    lab = np.asarray(r.Lab)
    n_stable = int(np.sum(lab == 1))

    print(f"record: 8 channels x {N} samples, {FS:g} Hz, seed {a.seed}; {BR} block rows, "
          f"orders 2-{ORDMAX} step 2")
    print(f"trussnb: {len(res.modes)} modes from {int(np.sum(res.poles.stable))} stable poles "
          f"of {len(res.poles.frequency)}; pyOMA2 run: {n_stable} poles labelled stable")
    head = ["exact [Hz], zeta", "trussnb SSI-cov (err %), zeta"]
    rows = [[f"{f:.3f}, {100 * z:.2f} %" for f, z in zip(f_true, z_true)],
            _row(f_true, z_true, np.array([m.frequency for m in res.modes]),
                 np.array([m.damping for m in res.modes]))]
    t_clus = None
    if a.clustering:
        from pyoma2.algorithms.data.run_params import Clustering
        t = time.perf_counter()
        alg.add_clustering(Clustering(name="c", quick="hier_avg"))
        alg.run_all_clustering()
        t_clus = time.perf_counter() - t
        c = alg.result.clustering_results["c"]
        head.append("pyOMA2 SSIcov + hier_avg clustering (err %), zeta")
        rows.append(_row(f_true, z_true, np.asarray(c.Fn), np.asarray(c.Xi)))
    print(" | ".join(head))
    for cells in zip(*rows):
        print(" | ".join(cells))
    print(f"median of {a.repeat}: trussnb SSI-cov with its clustering {t_ours:.3f} s "
          f"(target <= 1 s); pyOMA2 SSIcov run (no modes) {t_py:.3f} s; ratio trussnb / "
          f"pyOMA2 {t_ours / t_py:.2f}"
          + ("" if t_clus is None else f"; pyOMA2's clustering once {t_clus:.2f} s, run + "
             f"clustering {t_py + t_clus:.2f} s, ratio {t_ours / (t_py + t_clus):.3f}"))


if __name__ == "__main__":
    main()

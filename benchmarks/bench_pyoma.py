"""Benchmark: trussnb's modal identification against pyOMA2's FDD and FSDD.

    bash benchmarks/setup_bench_env.sh            # once: .venv-bench with pyOMA2
    .venv-bench/bin/python benchmarks/bench_pyoma.py [--cases undamaged damage09]
                                                     [--samples 1200 1440] [--repeat 7]

Same data for all: the full-profile cases' camera displacement
(``displacement.nc``, conversion "proposed", vertical component of the
measured sensors), 120 Hz, Welch with Hann segments of 512 samples and 50 %
overlap (pyOMA2: ``method_SD="per"``, ``nxseg=512``, ``pov=0.5``), and the
same prior knowledge: the nominal FE model's three vertical frequencies.

- trussnb "robust" and "classic" (:func:`trussnb.method.modal_id.identify_modes`,
  bands ±15 % around the prior, MAC against the prior's shapes);
- pyOMA2 FDD: ``mpe(sel_freq=prior, DF=1.5)`` (the line of largest s₁/s₂
  within ±1.5 Hz of each prior frequency);
- pyOMA2 FSDD: ``mpe(sel_freq=<its FDD frequencies>, DF1=0.3, DF2=1.0,
  MAClim=0.85, sppk=3, npmax=20)`` (its defaults but DF1, which at 0.1 Hz
  is narrower than the 0.234 Hz line spacing and finds no line; the bell
  ±1 Hz around its own FDD peak).

Prints, per case, record and mode, the error against the FE exact frequency
of the case (as built, damaged; from the parameters, not from the truth
file) and the MAC of the shape with the FE exact one; then the median
runtime of one identification (three modes, CSD included) over
``--repeat`` runs, and the ratios, all measured in this run.
"""
from __future__ import annotations

import argparse
import logging
import statistics
import time
import warnings

import numpy as np

from trussnb.io.case import case_file
from trussnb.io import conventions as cv
from trussnb.synth.world import case_model
from trussnb.method.modal_id import identify_modes, mac
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.model.prior import fe_prior

NPERSEG = 512
DF_FDD = 1.5     # pyOMA2 FDD search half-width [Hz] around each prior frequency


def _pyoma(y: np.ndarray, fs: float, prior: np.ndarray) -> dict:
    """pyOMA2 FDD then FSDD on one record: frequencies and shapes (channel, mode)."""
    from pyoma2.algorithms import FDD, FSDD
    from pyoma2.setup import SingleSetup

    setup = SingleSetup(y, fs=fs)
    fdd = FDD(name="FDD", nxseg=NPERSEG, method_SD="per", pov=0.5)
    fsdd = FSDD(name="FSDD", nxseg=NPERSEG, method_SD="per", pov=0.5)
    setup.add_algorithms(fdd, fsdd)
    setup.run_all()
    setup.mpe("FDD", sel_freq=list(prior), DF=DF_FDD)
    f_fdd = np.asarray(fdd.result.Fn, float)
    setup.mpe("FSDD", sel_freq=list(f_fdd), DF1=0.3, DF2=1.0, MAClim=0.85, sppk=3, npmax=20)
    return {"FDD": (f_fdd, np.asarray(fdd.result.Phi)),
            "FSDD": (np.asarray(fsdd.result.Fn, float), np.asarray(fsdd.result.Phi))}


def _trussnb(y, fs, bands, refs, method):
    est = identify_modes(y, fs, bands, nperseg=NPERSEG, reference_shapes=refs, method=method)
    return {"FDD": (np.array([e.frequency_fdd for e in est]), np.array([e.shape for e in est]).T),
            "EFDD": (np.array([e.frequency_efdd for e in est]),
                     np.array([e.shape for e in est]).T)}


def _median_s(fn, repeat: int) -> float:
    fn()                                    # warm-up (imports, caches)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", nargs="+",
                    default=["undamaged", "damage01", "damage04", "damage09", "damage10"])
    ap.add_argument("--samples", nargs="+", type=int, default=[1200, 1440])
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    logging.disable(logging.WARNING)
    warnings.simplefilter("ignore")
    import tqdm
    from functools import partialmethod
    tqdm.tqdm.__init__ = partialmethod(tqdm.tqdm.__init__, disable=True)
    from importlib.metadata import version

    print(f"pyOMA2 {version('pyoma-2')}, Welch Hann nperseg {NPERSEG}, 50 % overlap; "
          f"errors vs the FE exact frequency [%], MAC vs the FE exact shape\n")
    prior, bands, refs0 = fe_prior(load_params(a.cases[0], "full")["video.fps"])
    methods = [("trussnb robust", "EFDD"), ("trussnb robust", "FDD"),
               ("trussnb classic", "EFDD"), ("pyOMA2", "FSDD"), ("pyOMA2", "FDD")]
    head = (f"{'case':<10} {'n':>5} {'mode':>4} {'FE [Hz]':>8} | "
            + " | ".join(f"{m[8:] if m.startswith('trussnb') else m} {k}".rjust(19)
                         for m, k in methods))
    print(head)
    print("-" * len(head))
    errs = {m: [] for m in methods}
    macs = {m: [] for m in methods}
    timing_data = None
    for case in a.cases:
        p = load_params(case, "full")
        disp = cv.open_dataset(case_file(case_dir(case, "full"), "displacement"))
        yz = disp.displacement.sel(conversion="proposed", component="z").values
        keep = np.isfinite(yz).all(0)
        fs = 1.0 / float(disp.time.values[1] - disp.time.values[0])
        refs = [r[keep] / np.linalg.norm(r[keep]) for r in refs0]
        fe = case_model(p).modes(20)
        iv = np.flatnonzero(fe.vertical_order.values > 0)[:3]
        f_fe = fe.frequency.values[iv]
        phi_fe = [fe.shape.isel(mode=int(k)).sel(node=disp.node.values, dof="uz").values[keep]
                  for k in iv]
        for n in a.samples:
            y = yz[:n][:, keep]
            if timing_data is None:
                timing_data = (y, fs, refs)
            res = {"trussnb robust": _trussnb(y, fs, bands, refs, "robust"),
                   "trussnb classic": _trussnb(y, fs, bands, refs, "classic"),
                   "pyOMA2": _pyoma(y, fs, prior)}
            for k in range(3):
                cells = []
                for m in methods:
                    f, phi = res[m[0]][m[1]]
                    e = 100 * (f[k] / f_fe[k] - 1)
                    q = mac(phi[:, k], phi_fe[k])
                    errs[m].append(e)
                    macs[m].append(q)
                    cells.append(f"{e:+7.3f} % MAC {q:.3f}")
                print(f"{case:<10} {n:>5} {'V' + str(k + 1):>4} {f_fe[k]:8.3f} | "
                      + " | ".join(c.rjust(19) for c in cells))
    print("\nmean |error| [%] per mode (V1, V2, V3) and overall; mean MAC vs FE:")
    for m in methods:
        e = np.abs(np.reshape(errs[m], (-1, 3)))
        q = np.reshape(macs[m], (-1, 3))
        print(f"  {m[0] + ' ' + m[1]:<22} " + " ".join(f"{v:6.3f}" for v in e.mean(0))
              + f"  | {e.mean():6.3f}  | MAC " + " ".join(f"{v:.3f}" for v in q.mean(0)))

    print("\nknown answer: one SDOF mode (3 channels, white force, 600 s, 1e-3 noise), error [%]:")
    from trussnb.synth.response import integrate_modal
    rng = np.random.default_rng(3)
    for fn, z in ((27.23, 0.0137), (57.44, 0.018)):
        q = integrate_modal(np.array([2 * np.pi * fn]), np.array([z]),
                            rng.standard_normal((600 * 960, 1)), 1 / 960)[::8]
        ys = q @ np.array([[1.0, 0.6, -0.3]])
        ys = ys + 1e-3 * ys.std() * rng.standard_normal(ys.shape)
        ours = identify_modes(ys, 120.0, [(0.85 * fn, min(1.15 * fn, 59.9))], nperseg=NPERSEG,
                              reference_shapes=[np.array([1.0, 0.6, -0.3])])[0].frequency_efdd
        theirs = _pyoma(ys, 120.0, [fn])["FSDD"][0][0]
        print(f"  {fn:6.2f} Hz, zeta {z}: trussnb robust {100 * (ours / fn - 1):+.3f}   pyOMA2 "
              f"FSDD {100 * (theirs / fn - 1):+.3f}   (pyOMA2's time axis (n/2+1)/fs for n/2 "
              f"lags: {100 * ((NPERSEG / 2) / (NPERSEG / 2 + 1) - 1):+.3f})")

    y, fs, refs = timing_data
    t = {"trussnb robust (FDD+EFDD)": _median_s(
             lambda: identify_modes(y, fs, bands, nperseg=NPERSEG, reference_shapes=refs), a.repeat),
         "trussnb classic (FDD+EFDD)": _median_s(
             lambda: identify_modes(y, fs, bands, nperseg=NPERSEG, reference_shapes=refs,
                                    method="classic"), a.repeat),
         "pyOMA2 FDD (run+mpe)": _median_s(lambda: _pyoma_fdd_only(y, fs, prior), a.repeat),
         "pyOMA2 FDD+FSDD (as above)": _median_s(lambda: _pyoma(y, fs, prior), a.repeat)}
    base = t["trussnb robust (FDD+EFDD)"]
    print(f"\nruntime, one record of {len(y)} samples x {y.shape[1]} channels, three modes, "
          f"median of {a.repeat}:")
    for k, v in t.items():
        print(f"  {k:<28} {1e3 * v:8.1f} ms   {v / base:5.2f} x trussnb robust")


def _pyoma_fdd_only(y, fs, prior):
    from pyoma2.algorithms import FDD
    from pyoma2.setup import SingleSetup

    setup = SingleSetup(y, fs=fs)
    fdd = FDD(name="FDD", nxseg=NPERSEG, method_SD="per", pov=0.5)
    setup.add_algorithms(fdd)
    setup.run_all()
    setup.mpe("FDD", sel_freq=list(prior), DF=DF_FDD)
    return fdd.result.Fn


if __name__ == "__main__":
    main()

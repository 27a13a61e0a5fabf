"""Benchmark: one modal analysis (first 20 modes) of the truss.

    .venv/bin/python benchmarks/bench_modal.py

Prints the median wall time of (a) assembly + eigen solve and (b) the eigen
solve alone on pre-assembled K_E, K_G, M0 (what twin tuning repeats), against
the 50 ms budget, and the ratio of the two.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from trussnb.model.fe import FEModel, modal_analysis  # noqa: E402
from trussnb.model.structure import build_truss  # noqa: E402


def _median_ms(fn, repeat: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main(repeat: int = 31) -> None:
    truss = build_truss()
    model = FEModel.from_truss(truss)
    mats = model.matrices()
    full = _median_ms(lambda: modal_analysis(FEModel.from_truss(truss), n_modes=20), repeat)
    solve = _median_ms(lambda: modal_analysis(model, n_modes=20, matrices=mats), repeat)
    print(f"modal analysis, 20 modes, {model.n_dof - model.fixed.sum()} free DOF, "
          f"median of {repeat}:")
    print(f"  build + assemble + solve : {full:7.2f} ms   (budget 50 ms: "
          f"{'OK' if full < 50 else 'OVER'}, {full / 50:.2f} of it)")
    print(f"  solve on assembled K, M  : {solve:7.2f} ms   (ratio to full: {solve / full:.2f})")


if __name__ == "__main__":
    main()

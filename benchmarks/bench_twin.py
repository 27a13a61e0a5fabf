"""Benchmark: the whole 251³ exhaustive search of Eq. 13 against brute force.

    .venv/bin/python benchmarks/bench_twin.py

Times (a) the search as trussnb does it — an eigen sweep over G/E plus the
closed-form (a/b) scaling on all 15.8 million grid points — and (b) one
direct eigen solve (median of 21), multiplied by 251³: what brute force
would take. Target: (a) at most 10 s.
"""
from __future__ import annotations

import statistics
import time


from trussnb.model.fe import FEModel
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss
from trussnb.method.twin import GRID, exhaustive_search, sweep_shear_ratio, vertical_modes_at


def main() -> None:
    truss = build_truss()
    model = FEModel.from_truss(truss)
    sens = truss.sensor_nodes
    mats = model.matrices()
    f_exp, phi = vertical_modes_at(model, sens, E=1.05 * YOUNGS_MODULUS,
                                   G=0.97 * SHEAR_MODULUS, density=1.01 * DENSITY,
                                   matrices=mats)
    t0 = time.perf_counter()
    sweep = sweep_shear_ratio(model, sens, E=YOUNGS_MODULUS, G=SHEAR_MODULUS, density=DENSITY)
    t1 = time.perf_counter()
    res = exhaustive_search(sweep, f_exp, phi)
    t2 = time.perf_counter()
    one = []
    for _ in range(21):
        t = time.perf_counter()
        vertical_modes_at(model, sens, E=YOUNGS_MODULUS, G=SHEAR_MODULUS, density=DENSITY,
                          matrices=mats)
        one.append(time.perf_counter() - t)
    brute = statistics.median(one) * len(GRID) ** 3
    total = t2 - t0
    print(f"grid {len(GRID)}^3 = {len(GRID) ** 3:,} points")
    print(f"sweep over G/E ({len(sweep.r)} eigen solves): {t1 - t0:6.2f} s")
    print(f"closed-form scaling on the grid             : {t2 - t1:6.2f} s")
    print(f"whole search                                : {total:6.2f} s "
          f"(target <= 10 s: {'met' if total <= 10 else 'NOT met'})")
    print(f"one direct eigen solve (median of 21)       : {1e3 * statistics.median(one):6.1f} ms")
    print(f"brute force, 251^3 solves                   : {brute / 3600:6.1f} h "
          f"-> speed-up {brute / total:,.0f}x")
    print(f"optimum: E/rho factor {res.ratio_E_rho:.4f}, G/E factor {res.ratio_G_E:.4f}, "
          f"{len(res.ties)} tied grid points, J = {res.J:.2e}")


if __name__ == "__main__":
    main()

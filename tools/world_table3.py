"""Table 3's mean error per conversion [1e-4 m], per world, for the cases present.

    .venv/bin/python tools/world_table3.py [--profile quick] [--outputs DIR]

Reads ``table3.nc`` of every case of both worlds (``outputs/<profile>`` and
``outputs/field/<profile>``, or those under ``--outputs``) and prints the mean over
the cases each world has, with the proposed method's cut against un-optimised INV
and the paper's.
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import CASES
from trussnb.io.paths import case_dir


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--outputs", default=None)
    a = ap.parse_args()
    if a.outputs:
        os.environ["TRUSSNB_OUTPUTS"] = a.outputs
    for world in ("paper", "field"):
        rows = {}
        for c in CASES:
            f = case_file(case_dir(c, a.profile, world), "table3")
            if f.exists():
                t = cv.open_dataset(f)
                st = cv.settings_of(t).get("seeds") or cv.settings_of(cv.open_dataset(
                    case_file(case_dir(c, a.profile, world), "displacement"))).get("seeds", {})
                rows[c] = (dict(zip(map(str, t.conversion.values), 1e4 * t.error_std.values)),
                           st.get("role", "tune (before the split)"), st.get("run_seed"))
        if not rows:
            print(f"{world}: no cases")
            continue
        methods = list(next(iter(rows.values()))[0])
        mean = {m: float(np.mean([r[0][m] for r in rows.values()])) for m in methods}
        roles = sorted({r[1] for r in rows.values()})
        print(f"{world} world, {len(rows)} case(s) ({', '.join(rows)}), seeds: {', '.join(roles)}")
        for m in methods:
            print(f"  {m:<15} {mean[m]:.3f}")
        cut = 100 * (1 - mean["proposed"] / mean["OPTME_INV"])
        print(f"  proposed cuts un-optimised INV by {cut:.0f} % (paper: 70 %)")


if __name__ == "__main__":
    main()

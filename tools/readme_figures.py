"""The README's figures, from the full profile's saved datasets (after the batch).

    .venv/bin/python tools/readme_figures.py [--profile full]

Writes docs/table3_full.png and docs/fig9_full.png (the report's Table 3 bars
and Fig. 9 heat map); nothing is recomputed.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from trussnb import plots
from trussnb.evaluate import report# noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--profile", default="full", choices=("quick", "full"))
    a = ap.parse_args()
    out = ROOT / "docs"
    out.mkdir(exist_ok=True)
    plots.plot_table3(report.table3_table(a.profile)).savefig(
        out / f"table3_{a.profile}.png", dpi=90, bbox_inches="tight")
    plots.plot_correlation_heatmap(report.correlation(a.profile)).savefig(
        out / f"fig9_{a.profile}.png", dpi=80, bbox_inches="tight")
    print("wrote", out / f"table3_{a.profile}.png", out / f"fig9_{a.profile}.png")


if __name__ == "__main__":
    main()

"""Table 3 with each site compensation switched off in turn.

    .venv/bin/python tools/ablation.py ROOT [--profile quick] [--seeds report]
        [--cases undamaged damage01 ...] [--configs all none ...] [--set K=V ...]
        [--collect-only]

Runs the batch once per configuration of :data:`trussnb.evaluate.ablation.CONFIGS`
under ROOT (stage 00 rendered once, by ``all``), writes ROOT/ablation.nc, prints the
table and draws ROOT/ablation.png. ``--set`` goes to every configuration's batch
(e.g. ``--set site.ego_motion=false`` renders the same seeds without camera motion).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from trussnb.evaluate.ablation import CONFIGS, ablation_table, collect, run_ablation
from trussnb.io import conventions as cv
from trussnb.io.params import CASES


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root")
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--world", default="field")
    ap.add_argument("--seeds", default="report")
    ap.add_argument("--cases", nargs="+", default=list(CASES))
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="a params value for every configuration (over the ablation's own)")
    ap.add_argument("--collect-only", action="store_true")
    a = ap.parse_args()
    root = Path(a.root)
    if a.collect_only:
        path = root / "ablation.nc"
        cv.write_dataset(collect(root, cases=a.cases, profile=a.profile, world=a.world,
                                 configs=a.configs), path,
                         settings={"profile": a.profile, "world": a.world, "seeds": a.seeds,
                                   "cases": a.cases})
    else:
        path = run_ablation(root, cases=a.cases, profile=a.profile, world=a.world,
                            seeds=a.seeds, jobs=a.jobs, configs=a.configs,
                            extra=[x for kv in a.set for x in ("--set", kv)])
    print(ablation_table(path).to_string())
    from trussnb import plots

    fig = plots.plot_ablation(cv.open_dataset(path))
    fig.savefig(root / "ablation.png", dpi=120, bbox_inches="tight")
    print(f"wrote {path} and {root / 'ablation.png'}")


if __name__ == "__main__":
    main()

"""A field-world video and its clicks, as a user's own files (the README's worked example).

    .venv/bin/python tools/user_example.py OUT [--profile quick] [--case undamaged]

Renders (or reuses) the field-world case in the outputs folder, then writes into OUT
what a user of that bridge would have: bridge.mp4, control.csv, measurement.csv,
static.csv, checkerboard.avi and sensors.csv (its LVDTs' records;
trussnb.synth.user_example). Its truth stays behind.
"""
from __future__ import annotations

import argparse

from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.synth.pbgm import ensure_case
from trussnb.synth.user_example import user_files_from_case


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--profile", default="quick", choices=("quick", "full"))
    ap.add_argument("--case", default="undamaged")
    a = ap.parse_args()
    p = load_params(a.case, a.profile, world="field")
    folder = case_dir(a.case, a.profile, "field")
    ensure_case(p, folder, progress=True)
    for k, path in user_files_from_case(folder, a.out).items():
        print(f"{k:12s} {path}")


if __name__ == "__main__":
    main()

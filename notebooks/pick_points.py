# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Picking the points of your own video
#
# Click the points of a user case on the video's first frame and save them as the CSVs that `python -m trussnb new-case` reads. Modes: **control** (points of known 3-D coordinates, at least 6, not all on one plane: type X, Y, Z in metres), **measurement** (the points whose motion you want; their nominal X, Y, Z), **fixed** (static scene points: abutments, buildings behind) and **roi** (rectangles, press-drag-release). The toolbar's zoom and pan work as usual (a click then does not pick); **snap** moves a click to the sub-pixel corner or target centroid under it, or leaves it where it is. Select a point by clicking on it, drag it to move it, *delete* removes it; *apply* sets the typed label and coordinates.

# %% tags=["parameters"]
video = ""           # the video; "" for a frame of the quick field world's undamaged case
out = ""             # where *save* writes control_points.csv, measurement_points.csv, fixed_points.csv, rois.csv ("": outputs/picked_points/)
snap = "corner"      # "corner", "centroid" or "off"

# %%
# %matplotlib widget
from pathlib import Path

from trussnb.io.paths import outputs_dir
from trussnb.widgets import PointPicker

out = Path(out).resolve() if out else outputs_dir() / 'picked_points'   # never inside the repository's sources

if not video:  # a frame to try the picker on: the quick field world's undamaged case (rendered if missing)
    from trussnb.io.case import case_video
    from trussnb.io.params import load_params
    from trussnb.io.paths import case_dir
    from trussnb.synth.pbgm import ensure_case

    folder = case_dir('undamaged', 'quick', 'field')
    ensure_case(load_params('undamaged', 'quick', world='field'), folder)
    video = str(case_video(folder))
picker = PointPicker.from_video(video, out=out, snap=None if snap == 'off' else snap)
picker

# %% [markdown]
# What is picked so far (rerun after picking), then the command that makes the case from the saved files.

# %%
import pandas as pd

pd.DataFrame([(m, p.label, round(p.u, 2), round(p.v, 2), p.xyz) for m, ps in picker.model.points.items() for p in ps],
             columns=['mode', 'label', 'u [px]', 'v [px]', 'X, Y, Z [m]'])

# %%
# absolute paths: the command runs from any folder (this notebook's kernel runs in notebooks/)
print(f"python -m trussnb new-case NAME --video {Path(video).resolve()} --control-points {out / 'control_points.csv'} "
      f"--measurement-points {out / 'measurement_points.csv'} [--fixed-points {out / 'fixed_points.csv'}]")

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
# # 00 — The synthetic PBGM of one case
#
# The paper's videos are not public, so trussnb makes its own physics-based graphics model: the as-built FE truss under seeded ambient forces (modal superposition), rendered through this case's pinhole camera at 120 fps (SPEC §2–3). This notebook generates (or reuses) the case's data in `outputs/<case>/` and shows it.

# %% tags=["parameters"]
case = "undamaged"
profile = "quick"
overrides = {}  # params values over the YAML files (the batch's --set), dotted keys
jobs = 2        # rendering processes (how fast, not what)
force = False   # render again even if the case folder is complete

# %% [markdown]
# Its parameters are checked first (a misspelt one stops it). What it runs on this case,
# from the stage table
# (`trussnb.stages.table.STAGES`): each stage's function, the datasets it reads
# (from the undamaged reference case where marked) and those it writes.

# %%
from IPython.display import display
from trussnb.io.params import check_notebook_parameters, profile_note
from trussnb.stages.table import notebook_table

check_notebook_parameters(globals(), ('case', 'profile', 'overrides', 'jobs', 'force'), '00_pbgm')
display(profile_note(profile))
notebook_table('00_pbgm', case)

# %%
import json
import numpy as np
from trussnb import plots
from trussnb.io import conventions as cv
from trussnb.io.case import case_file, read_points
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.io.video import VideoReader
from trussnb.model.structure import node_number
from trussnb.io.worlds import world_of
from trussnb.stages.table import run_stage
from trussnb.evaluate.truth import truth_vertical_modes

params = load_params(case, profile, overrides=overrides)
folder = case_dir(case, profile, params.world)
world = world_of(params)  # what this case's world has: a truth, the SPEC truss, …
# the stage table's row: a synthetic world renders the case, a user's case imports its files
run_stage('pbgm', params, folder, force=force, jobs=jobs)
manifest = json.loads(case_file(folder, 'manifest').read_text())
if world.user:
    print(f"{case}: a user case, {manifest['frames']} frames at {manifest['fps']:.3f} frames/s, "
          f"{manifest['size'][0]}x{manifest['size'][1]} px, imported from {manifest['inputs']}")
else:
    print(f"{case} ({profile}): {manifest['frames']} frames, rendered at {manifest['render_fps']} frames/s")

# %% [markdown]
# ## First frame, sensors and picked calibration points
# Gold crosses: the sensors S1–S16 as a user clicks them; cyan circles: the calibration nodes on both depth levels (y = 0 and y = 0.3937), clicked with a seeded error of a few pixels.

# %%
with VideoReader(case_file(folder, 'video')) as vid:
    frame0 = vid.read(0)
picked = read_points(case_file(folder, 'picked_points'))
sensors = read_points(case_file(folder, 'sensor_points'))
plots.plot_frame_with_points(frame0, sensors=(sensors.labels, sensors.uv),
                             picked=(picked.labels, picked.uv), title=f'{case}: first frame');

# %% [markdown]
# ## The truth at mid-span and its spectrum
# Evaluation only: no measurement stage reads the truth. Dashed lines: the vertical bending frequencies of the model the truth was made from (stage 00 stores its modes: trussnb's as-built FE model in the paper world, the OpenSeesPy model in the field world).

# %%
if not world.truth:
    print('a user case has no truth: nothing to show here')
else:
    truth = cv.open_dataset(case_file(folder, 'truth'))
    fv = truth_vertical_modes(folder).frequency.values   # the truth's own model's
    d = truth.displacement
    mid_bottom = node_number('bottom', 'near', 7); mid_top = node_number('top', 'near', 7)
    plots.plot_truth_midspan(truth, mid_bottom, fe_frequencies=fv, nperseg=params['modal.nperseg']);

# %% [markdown]
# The forces are scaled so that the mid-span RMS is 1 mm and the top chord's lateral/vertical ratio 0.4 (SPEC §2), whatever the record length.

# %%
if world.truth:
    rms_z = float(d.sel(node=mid_bottom, component='z').std())
    rms_y = float(d.sel(node=mid_top, component='y').std())
    print(f'RMS vertical at mid-span {1e3 * rms_z:.3f} mm, RMS lateral of the top chord {1e3 * rms_y:.3f} mm (ratio {rms_y / rms_z:.2f})')
    print('FE vertical modes [Hz]:', np.round(fv, 3))

# %% [markdown]
# ## Realism checks of the field world
# Only for `world: field` (`--world field`): the frame beside the paper world's, the lens's distortion, the camera's ego-motion against the structure's motion, the rolling shutter's row delays, the sensor noise and the compression at 4× zoom (`trussnb.synth.realism`). Each effect's source: `docs/field_world.md`.

# %%
if world.site_effects:
    from trussnb.synth.realism import realism_checks

    plots.plot_realism(realism_checks(params, folder));
elif world.user:
    print('a user case: its site effects are those of the user\'s camera (notebook 03 removes what it can)')
else:
    print('paper world: no site effects (the paper\'s PBGM camera)')

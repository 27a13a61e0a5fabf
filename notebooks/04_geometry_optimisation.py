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
# # 04 — Pixels to metres and the geometry / depth-interpolation optimisation
#
# The paper's §2.2 (Eq. 10–11), Table 2, Fig. 6 and Table 3. Methods: **TR** (homography to a fronto-parallel view of the near plane, then one pixel-to-metre factor from the captured span), **OPTTR** (that factor times a correction fitted on the undamaged case), **INV** (Eq. 4, each node with its own projective depth) and the **proposed** optimised INV (scale factors l_long, l_lat, l_ver and N_int depth-interpolation points found by a mixed-integer GA on Eq. 10 for the undamaged case, then frozen). Beyond the paper, **OPTME/MX** (`trussnb.method.expansion`): the sensors' 3-D motion as a combination of the nominal FE model's first K mode shapes, whose modal coordinates are fitted to all 32 pixel coordinates of a frame through the DLT's Jacobian — the mode shapes make the out-of-plane motion, which every single-camera conversion above reads as in-plane motion, observable; per-axis factors fitted on the same undamaged reference.
#
# **Error measure.** Per sensor node, the standard deviation over time of (estimated − true) displacement, for the longitudinal (x) and the vertical (z) component; a case's figure is the mean of these 2 × 16 values.

# %% tags=["parameters"]
case = "undamaged"
profile = "quick"
overrides = {}  # params values over the YAML files (the batch's --set), dotted keys

# %% [markdown]
# Its parameters are checked first (a misspelt one stops it). What it runs on this case,
# from the stage table
# (`trussnb.stages.table.STAGES`): each stage's function, the datasets it reads
# (from the undamaged reference case where marked) and those it writes.

# %%
from IPython.display import display
from trussnb.io.params import check_notebook_parameters, profile_note
from trussnb.stages.table import notebook_table

check_notebook_parameters(globals(), ('case', 'profile', 'overrides'), '04_geometry_optimisation')
display(profile_note(profile))
notebook_table('04_geometry_optimisation', case)

# %%
import numpy as np
import pandas as pd
from trussnb import plots
from trussnb.evaluate.truth import write_table3
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.io.worlds import world_of
from trussnb.stages.convert import user_optimum
from trussnb.stages.table import run_stage

params = load_params(case, profile, overrides=overrides)
folder = case_dir(case, profile, params.world)
world = world_of(params)  # a user's own case: its reference sensors if any, no truth
# Eq. 10 runs on the undamaged reference case (a user case: on its own sensors, or its
# baseline visit's optimum is reused); the other cases reuse its optimum (the stage table)
opt = run_stage('geometry_optimisation', params)
if world.reference_optional:   # there may be no optimum: say which one the case uses
    opt, note = user_optimum(params, folder)
    print(f'{case}: {note}')

# %% [markdown]
# ## Table 2: initial and optimised parameters (undamaged case)

# %%
if not world.spec_truss and opt is not None:
    print(f'Eq. 10 optimum: l = {np.round(opt.scale_factor.values, 4)}, N_int = {int(opt.n_int)}, bars {opt.depth_bars.values.tolist()}')
elif world.spec_truss:
    t2 = pd.DataFrame({'initial': list(opt.bay_initial.values) + [2, float(opt.error_initial)],
                       'optimised': list(opt.bay_optimised.values) + [int(opt.n_int), float(opt.error_optimised)]},
                      index=['longitudinal [m]', 'lateral [m]', 'vertical [m]', 'depth interpolation points', 'error std [m]'])
    print(f'Eq. 10 optimum: l = {np.round(opt.scale_factor.values, 4)}, N_int = {int(opt.n_int)}')
    display(t2)

# %% [markdown]
# Whether the optimisation lowered the error of the undamaged reference (the test suite checks it).

# %%
if opt is not None:
    e0, e1 = 1e4 * float(opt.error_initial), 1e4 * float(opt.error_optimised)
    print(f'error std of INV {e0:.3f}e-4 m -> optimised {e1:.2f}e-4 m (lower: {e1 < e0})'
          + (' against the same sensors it was fitted on' if world.user else ''))

# %%
if opt is not None and 'eq10_best' in opt:
    plots.plot_convergence(opt.eq10_best.values, label='best Eq. 10',
                          quantity='RMS displacement error against the reference');

# %%
if opt is not None:
    plots.plot_node_errors(opt.node_error_initial.values, opt.node_error_optimised.values, opt.point.values);

# %% [markdown]
# ## This case in metres, every method; its row of Table 3 (evaluation)
# The displacements are saved as `displacement`; the errors against the truth (read only here, by `trussnb.evaluate.truth`) as `table3`, which notebook 07 gathers for all cases.

# %%
disp = run_stage('conversion', params)
if not world.truth:
    print('a user case has no truth: no Table 3; the measured displacement, RMS per point [mm]:')
    display((1e3 * disp.displacement.std('time')).to_series().unstack('component').round(4))
else:
    t3 = write_table3(params)

# %%
if world.truth:
    print(f'{case}: error std [1e-4 m] per method')
    for m, e, r in zip(t3.conversion.values, t3.error_std.values, t3.floor_ratio.values):
        print(f'  {m:<15} {1e4 * e:6.3f}   {r:5.2f} × the floor')
    print(f"tracking-noise floor: {t3.attrs['tracking_error_px']:.4f} px × "
          f"{1e3 * t3.attrs['metres_per_pixel']:.3f} mm/px = {1e4 * float(t3.floor):.3f}e-4 m "
          f"(what no conversion of one point can beat)")

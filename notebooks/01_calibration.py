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
# # 01 — DLT calibration
#
# The paper's §2.1 (Eq. 2–4): from the picked points and their *nominal* 3-D coordinates on two depth levels (y = 0 and y = 0.3937), the direct linear transformation gives the 3×4 projection matrix; padded with [0 0 0 1] it becomes the square S whose inverse maps (w u, w v, w, 1) back to (X, Y, Z, 1). The projective depth w of every point is listed explicitly.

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

check_notebook_parameters(globals(), ('case', 'profile', 'overrides'), '01_calibration')
display(profile_note(profile))
notebook_table('01_calibration', case)

# %%
import numpy as np
from trussnb.io.params import load_params
from trussnb.stages.calibrate import calibrate_case

params = load_params(case, profile, overrides=overrides)
cal = calibrate_case(params)
table = cal[['projective_depth', 'reprojection_error', 'backprojection_error']].to_dataframe().drop(columns=['node', 'role'], errors='ignore')
table['backprojection_error'] *= 1e3
table.rename(columns={'projective_depth': 'w [m]', 'reprojection_error': 'reprojection [px]', 'backprojection_error': 'back-projection [mm]'}).round(3)

# %%
print('projection matrix (rows scaled so that w is the depth in metres):')
print(np.array2string(cal.projection_matrix.values, precision=4, suppress_small=True))
print(f"RMS reprojection {np.sqrt(np.mean(cal.reprojection_error.values**2)):.3f} px, RMS back-projection {1e3 * np.sqrt(np.mean(cal.backprojection_error.values**2)):.3f} mm (Eq. 5 of the picked points)")

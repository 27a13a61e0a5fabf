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
# # 02 — GA refinement of the picked points
#
# The paper's Eq. 5: every picked coordinate may move within ±10 px (of a 1920-wide image); a GA (pymoo; population 200 and crossover rate 0.8 in the full profile) minimises the RMS physical error of the inverse projection. Because the data are synthetic we can also ask the question the GA cannot: are the refined points closer to the *true* projections? (Evaluation only, from `trussnb.evaluate.truth`.)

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

check_notebook_parameters(globals(), ('case', 'profile', 'overrides'), '02_ga_refinement')
display(profile_note(profile))
notebook_table('02_ga_refinement', case)

# %%
from trussnb import plots
from trussnb.evaluate import truth
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.io.video import VideoReader
from trussnb.stages.table import video_of
from trussnb.stages.refine import refine_case

params = load_params(case, profile, overrides=overrides)
folder = case_dir(case, profile, params.world)
ref = refine_case(params)

# %%
e0, e1 = 1e3 * ref.attrs['eq5_initial_m'], 1e3 * ref.attrs['eq5_final_m']
print(f'Eq. 5: picked {e0:.4f} mm -> refined {e1:.1f} mm (lower: {e1 < e0}) after '
      f"{ref.sizes['generation']} generations")

# %%
plots.plot_convergence(ref.eq5_best.values);

# %% [markdown]
# ## Against the truth (evaluation only)

# %%
from trussnb.io.worlds import world_of

world = world_of(params)  # a user's own case has no true projection to compare with
if not world.truth:
    print('a user case has no truth: the refinement is judged by Eq. 5 alone (above)')
else:
    err = truth.point_errors(folder, params, ref)
    closer = err.attrs['refined_rms_px'] < err.attrs['picked_rms_px']
    print(f"RMS distance to the true projection: picked {err.attrs['picked_rms_px']:.3f} px, refined {err.attrs['refined_rms_px']:.3f} px -> refinement brings the points {'closer to' if closer else 'farther from'} the truth")
    display(err[['picked_error', 'refined_error']].to_dataframe().round(3).T)

# %%
with VideoReader(video_of(params, folder)) as v:
    frame0 = v.read(0)
zoom = tuple(z for z in ('S1', 'S5', 'S13', 'TF10') if z in ref.point.values) or tuple(ref.point.values[:4])
plots.plot_refined_points(frame0, ref.point.values, ref.picked_uv.values, ref.refined_uv.values, err.true_uv.values if world.truth else None, zoom=zoom);

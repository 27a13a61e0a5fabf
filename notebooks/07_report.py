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
# # 07 — Report: every case together
#
# Reads what notebooks 00–06 saved for each case (nothing is recomputed), combined along a `case` dimension with the damaged member and its stiffness reduction as coordinates (`trussnb.evaluate.report`), and puts the paper's numbers beside ours where the paper prints them (its Tables 3 and 4 list the undamaged case and damage cases 1–5 only). Run by the batch (`python -m trussnb batch`) after the cases.

# %% tags=["parameters"]
profile = "quick"
world = "paper"  # the synthetic world whose cases are shown: paper or field
cases = None     # the cases to show; None: those whose stamps say their results are current
by_hand = None   # shown cases without a batch stamp (notebooks run by hand), marked *
left_out = None  # {case: why it is not shown}
ablation = ""    # an ablation.nc of tools/ablation.py (each site compensation off in turn); "": none

# %%
from IPython.display import display
from trussnb.io.params import check_notebook_parameters, profile_note

check_notebook_parameters(globals(), ('profile', 'world', 'cases', 'by_hand', 'left_out',
                                     'ablation'), '07_report')
display(profile_note(profile))

# %%
import json
import numpy as np
import pandas as pd
from trussnb import plots
from trussnb.evaluate import paper, report
from trussnb.io.params import profile_caveat
from trussnb.io.case import case_file
from trussnb.io.paths import case_dir, profile_dir
from trussnb.stages.table import REFERENCE_CASE
from trussnb.synth import pbgm

if cases is None:  # run by hand: the batch stamps say which results are current
    from trussnb.run.batch import report_inputs

    shown = report_inputs(profile, settings={'world.name': world})
    cases, by_hand, left_out = shown['cases'], shown['by_hand'], shown['left_out']
by_hand, left_out = list(by_hand or []), dict(left_out or {})
found = report.available_cases(profile, 'table4', cases, world=world)
label = {c: f'{c}*' if c in by_hand else c for c in found}  # * run by hand
display(report.case_status(found, by_hand, left_out))
if not found:
    raise RuntimeError(f'no case has complete, current results in the {profile} profile (see '
                       f'the table above): run the batch, python -m trussnb batch --profile {profile}')

# %% [markdown]
# Only complete, current results are shown: a case whose last run failed, whose inputs or
# code changed since, or that never ran is left out, and said so above. A case marked * has
# results from notebooks run by hand (no batch stamp); it is shown, marked.

# %%
summary = profile_dir(profile, world) / 'batch_summary.json'
if summary.exists():
    display(pd.DataFrame(json.loads(summary.read_text())).set_index('case')[['status', 'notebooks_run', 'seconds']])

# %%
print(f"{len(found)} case(s) with results ({profile} profile, {world} world): {', '.join(found) or 'none'}")
print(report.seed_note(profile, found, world=world))

# %% [markdown]
# ## Fig. 4: the eleven capture angles
# Frame 0 of every case's camera, rendered directly (undeformed).

# %%
plots.contact_sheet(pbgm.first_frames(profile, world=world));

# %% [markdown]
# ## Table 2: geometry and depth-interpolation optimisation (undamaged case)

# %%
report.table2(profile, world=world)

# %% [markdown]
# ## Table 3: displacement error std by method [1e-4 m]
# Per sensor node, the standard deviation over time of (estimated − true) displacement, x and z; a case's figure is the mean of the 32 values.

# %%
t3 = report.table3_table(profile, found, world=world).rename(index=label)
report.for_display(t3)

# %%
m = t3.loc['mean']
print(f"proposed, mean over {len(t3) - 1} case(s): {m[('proposed', 'ours')]:.3f}e-4 m (paper, all 11 cases: {1e4 * paper.TABLE3_MEAN_PROPOSED:.3f}e-4 m); un-optimised INV {m[('OPTME/INV', 'ours')]:.3f}e-4 m, cut by {100 * (1 - m[('proposed', 'ours')] / m[('OPTME/INV', 'ours')]):.0f} % (paper: {100 * (1 - m[('proposed', 'paper')] / m[('OPTME/INV', 'paper')]):.0f} %){profile_caveat(profile, short=True)}")
print(f"modal expansion OPTME/MX (beyond the paper): {m[('OPTME/MX', 'ours')]:.3f}e-4 m, {100 * (1 - m[('OPTME/MX', 'ours')] / m[('OPTME/INV', 'ours')]):.0f} % below INV")
floors = report.floor_table(profile, found, world=world)
plots.plot_table3(t3, floor=floors.loc['mean', 'floor [1e-4 m]'] if len(floors) else None);

# %% [markdown]
# ### Table 3 against the tracking-noise floor
# The measured tracking error at the sensors times the calibration's metres per pixel there is the error a conversion of one point cannot beat, whatever its geometry (evaluation: the tracking error needs the truth). Each method's error over that floor: near 1, only better tracking can help; the modal expansion combines points and can go below (the white-noise limit of projecting 32 coordinates onto 11 modes is √(11/32) = 0.59).

# %%
floors.rename(index=label).round(3) if len(floors) else print('no floor stored: rerun notebook 04')

# %% [markdown]
# ### Table 3 in both worlds
# The paper world (the paper's setting, exact reference) beside the field world (OpenSeesPy truth, a real site's camera, three LVDTs as the reference), with the same methods: the un-optimised INV error and the proposed method's cut per world, on the cases each world has results for.

# %%
both = report.table3_worlds(profile)
display(both.round(3)) if len(both) else print('only one world has results in this profile')

# %% [markdown]
# ## Table 4: modal properties, camera vs truth vs the FE model
# Same estimator on the same samples for camera and truth. "FE exact" is the model the truth was made from (stage 00 stores its modes): trussnb's as-built, damaged FE model in the paper world, the OpenSeesPy model in the field world; "nominal FE" is trussnb's FE model as built, the one the pipeline's models come from (the same as FE exact in the paper world). Paper's columns: its exact, identified and MAC.

# %%
t4 = report.table4_table(profile, found, world=world).rename(index=label, level='case')
print('record:', t4.attrs['record'])
report.for_display(t4)

# %% [markdown]
# Measurement fidelity (camera vs truth, same estimator, same samples), counted over cases and records: same FDD bin, EFDD within 0.1 %, MAC at least 0.99.

# %%
report.modal_targets(profile, found, world=world)

# %% [markdown]
# The same counts when the modal identification runs on the modal expansion's displacements (OPTME/MX; `table4_mx`).

# %%
report.modal_targets(profile, found, key='table4_mx', world=world)

# %% [markdown]
# ## Fig. 9: correlation coefficients (Eq. 12) of every sensor in every case

# %%
rho = report.correlation(profile, found, world=world)
rho = rho.assign_coords(case=[label[str(c)] for c in rho.case.values])
print(f'smallest {float(rho.min()):.4f}, mean {float(rho.mean()):.4f} (paper: all '
      f'above 0.985){profile_caveat(profile, short=True)}')
plots.plot_correlation_heatmap(rho);

# %% [markdown]
# ## Table 5: the digital twin before and after tuning

# %%
if case_file(case_dir(REFERENCE_CASE, profile, world), 'twin').exists():
    t5 = report.table5_table(profile, world=world)
    print(f"{t5.attrs['n_ties']} tied grid points: E/rho factor {t5.attrs['E_over_rho']:.4f}, G/E factor {t5.attrs['G_over_E']:.4f}")
    display(report.for_display(t5, 4))
else:
    print('the undamaged case has no tuned twin (notebook 06) yet')

# %% [markdown]
# ## Fig. 11: damaged twins against the truth and the camera

# %%
tw = report.damaged_twins(profile, found, world=world)
if len(tw):
    tw = tw.rename(index=label, level='case')
    names = list(dict.fromkeys(tw.index.get_level_values('case')))
    def get(col):
        return tw[col].to_numpy().reshape(len(names), 3)
    ci = np.stack([get('camera CI low [Hz]'), get('camera CI high [Hz]')], axis=-1)
    plots.plot_twin_comparison(names, get('truth EFDD [Hz]'), get('camera EFDD [Hz]'),
                               get('damaged twin [Hz]'), camera_ci=ci)
    display(tw.round(3))
else:
    print('no damaged case has results yet')

# %% [markdown]
# ## Is there damage, and where
# Per damaged case and vertical mode: the true (FE exact) frequency shift and its size in standard errors, the measured shift with its interval, whether the test detected the case, and the rank of the true member's group among the localisation's candidates (1: first) with the top three (Table 1 indices).

# %%
from trussnb.evaluate.damage import damage_table

dt_ = damage_table(profile, found, world=world)
if len(dt_):
    dt_ = dt_.rename(index=label, level='case')
    display(dt_.round(3))
    per_case = dt_.groupby(level='case').first()
    rank = pd.to_numeric(per_case["true member's rank"], errors="coerce")   # "not in the top N": NaN
    print(f"detected {int(per_case.detected.sum())} of {len(per_case)}; true member first in "
          f"{int((rank == 1).sum())}, in the top 3 in {int(rank.between(1, 3).sum())}")
else:
    print('no damaged case has a damage assessment yet')

# %% [markdown]
# ## Measuring on a site: each compensation switched off in turn
#
# Table 3's mean error with every site compensation on (`all`), off (`none`: the pipeline without site compensations) and all but one (`tools/ablation.py`, `docs/site_measurement.md`); the cut is against un-optimised INV with none.

# %%
if ablation:
    from trussnb.evaluate.ablation import ablation_table
    from trussnb.io import conventions as cv

    display(ablation_table(ablation))
    plots.plot_ablation(cv.open_dataset(ablation));
else:
    print('no ablation given (the parameter ablation: a tools/ablation.py result)')

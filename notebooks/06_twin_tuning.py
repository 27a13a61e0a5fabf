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
# # 06 — Digital twin tuning
#
# The paper's §4 (Eq. 13, Table 5, Figs. 10–11). The twin is the *nominal* FE model; the factors of E, G and ρ range over [0.95, 1.2] with step 1e-3 — all 251³ ≈ 15.8 million points — and Eq. 13 (equal weights: squared relative frequency error plus 1 − MAC, first three vertical modes at the 16 sensors) is evaluated at every one, exactly, through the scaling λ(aE, cG, bρ) = (a/b) λ(E, (c/a) G, ρ) and a sweep over c/a. Only E/ρ and G/E are identifiable, so the result is a set of tied points.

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

check_notebook_parameters(globals(), ('case', 'profile', 'overrides'), '06_twin_tuning')
display(profile_note(profile))
notebook_table('06_twin_tuning', case)

# %%
import pandas as pd
from trussnb import plots
from trussnb.evaluate.truth import write_damaged_twin
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.io.worlds import world_of
from trussnb.stages.table import is_reference, run_stage
from trussnb.stages.tune import twin_table

params = load_params(case, profile, overrides=overrides)
folder = case_dir(case, profile, params.world)
world = world_of(params)  # a user's own case: the twin of its structure.yaml, if any
# the twin is tuned on the undamaged reference case (a user case: on its baseline visit);
# the other cases reuse it (the stage table)
twin = run_stage('twin', params)
if twin is None:
    print('this user case has no structure.yaml (new-case --structure): no twin to tune')
a = None if twin is None else twin.attrs

# %%
if a is not None and 'baseline' in a:
    print(f"a later visit of {a['baseline']!r}: its twin (E/rho factor {a['E_over_rho_factor']:.4f}, G/E factor {a['G_over_E_factor']:.4f}) is reused; the table below shows how this visit's modes moved")
elif a is not None:
    print(f"optimum J = {a['J_optimum']:.4g}: E/rho factor {a['E_over_rho_factor']:.4f}, G/E factor {a['G_over_E_factor']:.4f}, {a['n_ties']} tied grid points; G factors within {100 * a['tolerance']:.0f} % of the optimum: {a['G_range_within_tolerance']}")

# %% [markdown]
# ## Table 5: initial and tuned twin

# %%
if twin is not None:
    if 'baseline' not in a:
        print(f"one tied point: E = {a['tuned_E_Pa'] / 1e9:.2f} GPa, G = {a['tuned_G_Pa'] / 1e9:.2f} GPa, rho = {a['tuned_rho']:.0f} kg/m3 (initial {a['nominal_E_Pa'] / 1e9:.1f} GPa, {a['nominal_G_Pa'] / 1e9:.1f} GPa, {a['nominal_rho']:.0f} kg/m3)")
    display(twin_table(twin).round(4))

# %%
if twin is not None and 'experiment_shape' in twin:
    plots.plot_mode_shapes(twin.experiment_shape.values, twin.tuned_shape.values, twin.point.values, title='Fig. 10(b): identified vs tuned twin', macs=twin.tuned_mac.values, names=('identified (camera)', 'tuned twin'), sources=('camera', 'twin'));

# %% [markdown]
# ## This case's damaged twin against the truth and the camera (Fig. 11; evaluation)
# The tuned twin with this case's Table 1 damage, saved as `twin_damaged`; notebook 07 shows all cases together.

# %%
if world.truth:
    if is_reference(case):
        print('the undamaged case: the tuned twin above is its twin')
    else:
        dt = write_damaged_twin(params)
        t4 = cv.open_dataset(case_file(folder, 'table4')).isel(record=-1)
        display(pd.DataFrame({'FE exact [Hz]': t4.fe_frequency.values,
                              'truth EFDD [Hz]': t4.truth_frequency_efdd.values,
                              'camera EFDD [Hz]': t4.camera_frequency_efdd.values,
                              'damaged twin [Hz]': dt.frequency.values},
                             index=['mode 1', 'mode 2', 'mode 3']).round(3))

# %% [markdown]
# ## Is there damage, and where
# This case's modes against the undamaged case's (a user case: against its baseline visit), beyond their bootstrap uncertainty: one-sided frequency falls (a stiffness loss lowers every frequency) and MAC deficits, the smallest p Šidák-adjusted, so testing several modes does not multiply false alarms (`trussnb.method.detection`). Then every member of the twin tuned on the undamaged case (Eq. 13's E, G, ρ, and its cross frames' stiffness set on V2's lateral–torsional neighbour that the record shows, `trussnb.method.cross_frames`) is screened for the one stiffness loss (0–0.95 of E) that best explains the changes (`trussnb.method.localisation`): the frequency changes, and the shape changes of the modes whose twin has no other mode within 10 % (a close neighbour mixes into a mode's shape change by an amount the twin gets wrong; the table's last two columns); members the data cannot tell apart are one group, and the best one's reduction has an interval. Nothing here reads the damage the case was made with.

# %%
from trussnb.stages.damage import damage_summary

dmg = run_stage('damage', params)   # None on the reference case: nothing to compare with
if dmg is None:
    print('the undamaged case: nothing to compare with' if is_reference(case)
          else 'a user case without a baseline visit or a structure.yaml: nothing to compare with' if world.user
          else 'no modal uncertainty (modal.bootstrap: 0): no test of damage')
else:
    print(f"the localisation twin: {dmg.attrs['cross_frame_note']}")
    print(f"damage {'DETECTED' if dmg.attrs['detected'] else 'not detected'}: p = {dmg.attrs['p_value']:.3g} (level {dmg.attrs['alpha']}); "
          f"best: member {int(dmg.candidate_index[0])} of Table 1 (FE member {int(dmg.candidate_member[0])}), "
          f"E reduced by {float(dmg.candidate_reduction[0]):.2f}, interval {dmg.attrs['reduction_interval']}"
          + ("" if dmg.attrs['single_member_fits'] else
             f"; but no single member's loss explains the changes within their errors (J = {float(dmg.candidate_objective[0]):.0f} for {dmg.attrs['n_observations']} observations): read the ranking with care"))
    modes_t, cand_t = damage_summary(dmg)
    display(modes_t.round(4))
    display(cand_t.round(3))

# %% [markdown]
# The truth's member marked (evaluation: the case's Table 1 damage, read only here).

# %%
if dmg is not None:
    true = None
    if world.truth:
        from trussnb.evaluate.damage import true_rank
        from trussnb.model.structure import build_truss

        true = build_truss().member_by_index(params['damage.member'])
        rank = true_rank(dmg, true)
        shown = rank if rank is not None else f"not in the top {int(dmg.candidate_member.size)}"
        print(f"true: member {params['damage.member']} of Table 1 (FE member {true}), "
              f"reduction {params['damage.reduction']}: its group's rank {shown}")
    plots.plot_localisation(dmg, true_member=true);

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
# # 07 — Report of your own cases (the user world)
#
# What each user case measured, read from what notebooks 04–06 saved (`trussnb.stages.user_report`; nothing is recomputed). A user case has no truth, so there is no error here against one: the modes found, the conversion they came from and why, the twin tuned on the structure file, and how a later visit's modes moved from its baseline visit's. Run by the batch (`python -m trussnb batch --world user`) after the cases.

# %% tags=["parameters"]
profile = "quick"
cases = None     # the user cases to show; None: every user case with saved modes

# %%
from IPython.display import display
from trussnb.io.params import check_notebook_parameters, profile_note

check_notebook_parameters(globals(), ('profile', 'cases'), '07_user_report')
display(profile_note(profile))

# %%
from trussnb import plots
from trussnb.stages import user_report
from trussnb.io.conventions import open_dataset
from trussnb.io.case import case_file
from trussnb.io.paths import case_dir

shown = user_report.user_cases_with_results(profile, cases)
print(f"user cases shown: {', '.join(shown) if shown else 'none has saved modes yet (python -m trussnb new-case, then batch --world user)'}")

# %% [markdown]
# ## Each case: its conversion, its Eq. 10 fit and its twin
# The conversion is the proposed method (Eqs. 10–11) when the case has reference sensors or its baseline visit had them, the plain inverse projection (Eq. 4) otherwise — the column "why" says which. The Eq. 10 errors are against the same sensors the geometry was fitted on, not an independent check.

# %%
if shown:
    display(user_report.user_summary(profile, shown).round(4))

# %% [markdown]
# ## The modes found
# Found without a prior (`trussnb.method.mode_detection`), each paired with the structure file's FE mode most like it where the case has one.

# %%
if shown:
    display(user_report.user_modes(profile, shown).round(4))

# %%
for c in shown:
    fig = plots.plot_found_modes(open_dataset(case_file(case_dir(c, profile, 'user'), 'modal_id')))
    fig.suptitle(c, y=1.02)

# %% [markdown]
# ## Later visits against their baseline
# Each baseline mode matched to the visit's found mode of highest MAC; the change in frequency and the baseline twin's frequency. Whether a change is damage or the record's own scatter needs the modes' uncertainty: the damage test of notebook 06.

# %%
changes = user_report.user_changes(profile, shown)
if len(changes):
    display(changes.round(4))
else:
    print('no shown case names a baseline visit (new-case --baseline)')

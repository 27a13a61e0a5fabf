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
# # 05 — Modal identification
#
# The paper's §3.4–3.5, Table 4, Figs. 7–9: frequency-domain decomposition (Welch CSD of the 16 sensors' vertical displacement, Hann, 512-sample segments; SVD at every line), then a refined estimator below the bin. Picking is automatic and reproducible: in ±15 % bands around the *nominal* FE model's vertical modes, each line's singular vector (of the first two) that best matches the model's shape is followed, lines with MAC < 0.8 against it are dropped, and the highest smoothed peak is the mode — so a lateral–torsional neighbour, even a dominant one, is not taken for it. Frequency and damping come from EFDD on the spectrum projected onto the identified shape (the FSDD idea), with the bell down to 20 % of the peak, an AR(2) fit of its correlation function and the bell's own bias iterated out (`trussnb.method.modal_id`). The truth is analysed by the same estimator on the same samples (evaluation only).
#
# `evaluation.long_record_s` > 0 (a params value) adds a long truth-only record of the same ambient response (nothing rendered) to show the estimator converging on the FE exact frequencies.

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

check_notebook_parameters(globals(), ('case', 'profile', 'overrides'), '05_modal_id')
display(profile_note(profile))
notebook_table('05_modal_id', case)

# %%
import numpy as np
import pandas as pd
from trussnb import plots
from trussnb.evaluate.truth import write_table4, write_table4_mx
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.io.worlds import world_of
from trussnb.stages.identify import uncertainty_table
from trussnb.stages.table import run_stage
from trussnb.stages.user_report import found_modes_table

params = load_params(case, profile, overrides=overrides)
folder = case_dir(case, profile, params.world)
world = world_of(params)  # a user's own case: no FE prior, no truth
n_seg = params['modal.nperseg']
modal = run_stage('modal_id', params)
if world.finds_every_mode:  # every mode the record shows (no bands, no prior: trussnb.method.mode_detection)
    print('a user case: no FE prior, so every mode the record shows is found; no truth, so no '
          'Table 4. Exported: the modal_id dataset, modes.csv and modes.uff (UFF 15/55/58)')
    print(f"displacements: {modal.attrs['conversion']} ({modal.attrs.get('conversion_note', '')})")
    display(found_modes_table(modal).round(4))
    plots.plot_found_modes(modal);
else:
    t4 = write_table4(params)  # evaluation: camera vs truth vs FE
if world.truth:
    table = pd.DataFrame({
        'FE exact [Hz]': np.tile(t4.fe_frequency.values, t4.sizes['record']),
        'nominal FE [Hz]': np.tile(t4.nominal_fe_frequency.values, t4.sizes['record']),
        'truth FDD': t4.truth_frequency_fdd.values.ravel(),
        'camera FDD': t4.camera_frequency_fdd.values.ravel(),
        'truth EFDD': t4.truth_frequency_efdd.values.ravel(),
        'camera EFDD': t4.camera_frequency_efdd.values.ravel(),
        'MAC': t4.mac.values.ravel()},
        index=pd.MultiIndex.from_product([t4.record.values, t4.mode.values], names=['record', 'mode']))
    display(table.round(4))

# %%
if world.truth:
    w = t4.isel(record=-1)
    for k, m in enumerate(w.mode.values):
        print(f'V{m}: FE {w.fe_frequency.values[k]:7.3f} Hz, camera FDD '
              f'{w.camera_frequency_fdd.values[k]:7.3f} Hz (truth '
              f'{w.truth_frequency_fdd.values[k]:7.3f}), MAC {w.mac.values[k]:.2f}')
    print(f'Eq. 12: smallest correlation {np.nanmin(t4.correlation.values):.2f}')

# %% [markdown]
# On the quick profile (2 s of video, 128-sample segments, lines 0.94 Hz apart) a mode's
# band may hold no spectral line whose shape matches the prior closely; the identification
# then warns ("no peak … resembles the expected shape") and takes the band's highest
# peak — a limit of the short record, not an error; the full profile's 12 s do not warn.
#
# Camera against truth, per record and mode: same FDD bin, relative EFDD difference, MAC of the shapes, and the camera's MAC against the FE model.

# %%
if world.truth:
    display(t4[['same_fdd_bin', 'efdd_difference', 'mac', 'mac_fe']].to_dataframe().round(4))

# %% [markdown]
# The same identification on the modal expansion's displacements (OPTME/MX, notebook 04), whose vertical component is free of the out-of-plane motion the other conversions read into it — but lies in the span of the nominal model's shapes. Saved as `table4_mx` (evaluation).

# %%
if world.truth:
    t4_mx = write_table4_mx(params)
    display(pd.DataFrame({'MAC, proposed': t4.mac.values.ravel(), 'MAC, OPTME/MX': t4_mx.mac.values.ravel(),
                          'EFDD diff, proposed': t4.efdd_difference.values.ravel(),
                          'EFDD diff, OPTME/MX': t4_mx.efdd_difference.values.ravel()},
                         index=pd.MultiIndex.from_product([t4.record.values, t4.mode.values], names=['record', 'mode'])).round(4))

# %% [markdown]
# ## How sure: each mode's standard error and interval
# A parametric bootstrap of the record (`trussnb.method.uncertainty`): the record's own model (its identified modes, their modal levels, the channels' noise) simulated `modal.bootstrap` times at the record's length, each copy identified by the same estimator; the spread is the standard error, the mean offset the estimator's bias, and the interval (at `modal.ci_level`) is corrected for it.

# %%
if 'frequency_se' in modal:
    display(uncertainty_table(modal).round(4))
else:
    print('modal.bootstrap = 0: no uncertainty')
ci = (np.c_[modal.frequency_ci_low.values[-1], modal.frequency_ci_high.values[-1]]
      if 'frequency_ci_low' in modal else None)

# %%
if world.truth:
    truth = cv.open_dataset(case_file(folder, 'truth'))
    disp = cv.open_dataset(case_file(folder, 'displacement'))
    node = int(disp.node.values[1])
    plots.plot_psd_compare(disp.time.values, truth.displacement.sel(node=node, component='z').values, disp.displacement.sel(conversion='proposed', point='S2', component='z').values, label='of sensor S2', nperseg=n_seg, fe_frequencies=t4.fe_frequency.values, intervals=ci);

# %%
if world.truth:
    rec = modal.record.values[-1]
    ts = t4.truth_shape.sel(record=rec).values   # the truth by stage 05's own estimator (Table 4)
    shape_ci = (np.stack([modal.shape_ci_low.sel(record=rec).values, modal.shape_ci_high.sel(record=rec).values], axis=1)
                if 'shape_ci_low' in modal else None)
    plots.plot_mode_shapes(ts, modal.shape.sel(record=rec).values, modal.point.values, title=f'{case}: truth vs camera (camera: its intervals)', macs=t4.mac.sel(record=rec).values, intervals_b=shape_ci);

# %% [markdown]
# ## Long records: does the refined estimator converge on the FE exact value?
# Paper world only. Error of EFDD against the as-built FE model's frequency, for growing lengths of one long truth record of the paper world's modal superposition (nothing rendered), with the random-error limit √(ζ / (2π f T)). The forces are band-limited at `excitation.band_hz` (the paper world's default is just above V3); a 100 Hz band shows what that edge costs. The field world's truth is an OpenSeesPy integration, not this superposition, so it has no long record here.

# %%
long_record_s = params['evaluation.long_record_s']
if not world.truth:
    print('a user case: no truth, no long record')
elif params['truth.engine'] != 'modal' and long_record_s > 0:
    print('the field world: no long record (it would be the paper world\'s modal superposition, '
          'not this world\'s OpenSeesPy truth; run the paper world to see the convergence)')
elif long_record_s > 0:
    from trussnb.evaluate.long_record import long_truth_record, record_convergence
    T = [t for t in (30, 60, 150, 300, 600, 1200) if t <= long_record_s]
    conv = [record_convergence(long_truth_record(params, duration_s=long_record_s, band_hz=b), nperseg=n_seg, durations=T) for b in (None, 100.0)]
    plots.plot_record_convergence(conv, labels=[f"force band {params['excitation.band_hz']:g} Hz", 'force band 100 Hz'])
else:
    print('evaluation.long_record_s = 0: no long record (the full batch runs 600 s for the undamaged case and damage10)')

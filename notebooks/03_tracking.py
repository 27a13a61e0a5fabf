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
# # 03 — Tracking: the improved KLT and its two outlier filters
#
# The paper's §2.2 and Fig. 5(b, c): a fixed-size ROI around every GA-refined sensor point, minimum-eigenvalue (ME) or Harris (HA) features, pyramidal Lucas–Kanade against the first frame, lost tracks (OpenCV status or forward–backward error) left out, then the RMSE-band (Eq. 6–7) and SVD-similarity (Eq. 8–9) filters. The node's displacement is the mean of the kept tracks.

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

check_notebook_parameters(globals(), ('case', 'profile', 'overrides'), '03_tracking')
display(profile_note(profile))
notebook_table('03_tracking', case)

# %%
import pandas as pd
from trussnb import plots
from trussnb.evaluate import truth
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.io.video import VideoReader
from trussnb.stages.table import video_of
from trussnb.stages.track import track_case, track_tutorial_ha, track_variants

params = load_params(case, profile, overrides=overrides)
folder = case_dir(case, profile, params.world)
from trussnb.io.worlds import world_of

world = world_of(params)  # a user's own case: no truth, no Table 3 baselines
ds = track_case(params)  # the settings are the params' tracking section
print(f"detector {params['tracking.detector']}, RMSE-band filter {params['tracking.rmse_filter']}, "
      f"SVD filter {params['tracking.svd_filter']}")
if 'dropped_by' in ds:  # KLT features (ME, HA): which were kept, which dropped and why
    print(ds.dropped_by.to_series().replace('', 'kept').value_counts().to_string())
else:  # DIC subset matching: one subset per sensor, its match quality
    print(f"{int(ds.converged.sum())} of {ds.converged.size} matches converged; "
          f"median ZNCC {float(ds.zncc.median()):.4f}")

# %% [markdown]
# ## Features of one ROI (Fig. 5b)

# %%
with VideoReader(video_of(params, folder)) as v:
    frame0 = v.read(0)
roi = 'S5' if 'S5' in ds.point.values else str(ds.point.values[len(ds.point) // 2])
if 'track' in ds:
    plots.plot_roi_features(frame0, ds, roi);
else:
    print('tracking.detector = DIC: one subset per sensor, no features to show')

# %% [markdown]
# ## Member masks
# The tubes at each sensor's node, projected by stage 02's calibration (and its lens) from the structure (the SPEC truss, or the case's `structure.yaml`), shrunk by `tracking.mask_margin_px` and moved onto the first frame's tube edges (`tracking.mask_align_px`). With `tracking.member_mask` on, the KLT features are detected on them and the DIC subsets matched over them (ZNSSD over the mask); the yellow dots are the kept features.

# %%
from trussnb.stages.track import case_member_masks, case_structure, tracking_settings

if case_structure(params) is None:
    print('no structure with a tube section (a structure.yaml): no member masks')
else:
    masks = case_member_masks(params)
    labels = [str(p) for p in ds.point.values]
    centres = (ds.reference_uv_image if 'reference_uv_image' in ds else ds.reference_uv).values
    kept = ({p: ds.track.values[0][(ds.feature_point.values == p) & ds.kept.values]
             for p in labels} if 'track' in ds else None)
    print(f"tracking.member_mask {params['tracking.member_mask']}; masks moved by "
          f"{sum(abs(s).max() > 0 for s, _ in masks.shifts.values())} of {len(masks)} alignments")
    plots.plot_member_masks(frame0, masks, centres, labels, features=kept,
                            half_size=tracking_settings(params, frame0.shape[1]).roi_size // 2);

# %% [markdown]
# ## Three settings against the truth (Fig. 5c; evaluation only)
# (1) the raw clicks with every feature, (2) the GA-refined points with every feature, (3) the refined points with the filtered features.

# %%
if not world.truth:
    print('a user case has no truth: the tracking error cannot be measured here')
else:
    runs = {**track_variants(params), 'refined, filtered': ds}
    errs = {k: truth.tracking_errors(folder, params, r) for k, r in runs.items()}
    table = pd.DataFrame({k: e.error_std.sel(axis='v').to_series() for k, e in errs.items()})
    table.loc['mean'] = table.mean()
    print('std over time of the vertical (v) pixel error per sensor [px]')
    display(table.round(4).T)

# %% [markdown]
# ## Harris features on the raw clicks (for Table 3's HA columns)
# The paper's tutorial baseline tracks Harris corners around the clicked points, without the filters; stage 04 needs it.

# %%
if not world.spec_truss:
    print('a user case: no Table 3, so no Harris baseline')
else:
    ha = track_tutorial_ha(params)
    print(f"HA on the picked points: {int(ha.kept.sum())} of {ha.sizes['feature']} features kept")

# %%
if not world.truth:  # the measured motion alone
    plots.plot_track_comparison(ds.time.values, None, {'tracked': ds.displacement_px.sel(point=roi, axis='v').values}, t_max=1.0, point=str(roi));
else:
    k = 'S5'
    truth_v = errs['refined, filtered'].true_displacement.sel(point=k, axis='v').values
    plots.plot_track_comparison(ds.time.values, truth_v, {name: r.displacement_px.sel(point=k, axis='v').values for name, r in runs.items()}, t_max=1.0, point=k);

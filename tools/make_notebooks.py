"""Write the stage notebooks (sources, no outputs) from the cell lists below.

    .venv/bin/python tools/make_notebooks.py              # sources
    .venv/bin/python tools/make_notebooks.py --reference  # + nbval's expected outputs

The .ipynb files under notebooks/ are the sources papermill executes; this
script keeps them tidy (tagged parameters cell, stable cell ids, no outputs).

The one exception is the few cells marked ``# NBVAL_CHECK_OUTPUT``: their
printed key numbers are the expectations ``pytest --nbval-lax`` compares
with (issue 9), so they keep their output. ``--reference`` executes every
notebook with its default parameters (undamaged, quick) in a temporary
output folder and stores those cells' outputs; without it, a checked cell
keeps its stored output as long as its source is unchanged.
"""
import os
import sys
import tempfile
from pathlib import Path

import nbformat as nbf

ROOT = Path(__file__).resolve().parents[1]
CHECK = "# NBVAL_CHECK_OUTPUT"


def notebook(cells):
    nb = nbf.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    for i, (kind, src, *tags) in enumerate(cells):
        c = nbf.v4.new_markdown_cell(src) if kind == "md" else nbf.v4.new_code_cell(src)
        c["id"] = f"cell-{i:02d}"  # stable ids: regenerating changes nothing
        if tags:
            c.metadata["tags"] = list(tags)
        nb.cells.append(c)
    return nb


NB00 = [
    ("md", "# 00 — The synthetic PBGM of one case\n\n"
           "The paper's videos are not public, so trussnb makes its own physics-based graphics "
           "model: the as-built FE truss under seeded ambient forces (modal superposition), "
           "rendered through this case's pinhole camera at 120 fps (SPEC §2–3). This notebook "
           "generates (or reuses) the case's data in `outputs/<case>/` and shows it."),
    ("code", 'case = "undamaged"\nprofile = "quick"\njobs = 2\nforce = False', "parameters"),
    ("code", "import json\nimport numpy as np\nimport matplotlib.pyplot as plt\n"
             "from trussnb.io import conventions as cv
from trussnb.synth import pbgm
from trussnb import plots\n"
             "from trussnb.synth.world import case_model\nfrom trussnb.model.structure import node_number\nfrom trussnb.io.params import load_params\n"
             "from trussnb.io.video import VideoReader\n\n"
             "params = load_params(case, profile)\nfiles = pbgm.ensure_case(params, force=force, jobs=jobs)\n"
             "manifest = json.loads(files['manifest'].read_text())\n"
             "print(f\"{case} ({profile}): {manifest['frames']} frames, rendered at "
             "{manifest['render_fps']} frames/s\")"),
    ("md", "## First frame, sensors and picked calibration points\n"
           "Gold crosses: the sensors S1–S16 as a user clicks them; cyan circles: the "
           "calibration nodes on both depth levels (y = 0 and y = 0.3937), clicked with a "
           "seeded error of a few pixels."),
    ("code", "with VideoReader(files['video']) as vid:\n    frame0 = vid.read(0)\n"
             "picked = pbgm.read_points(files['picked'])\nsensors = pbgm.read_points(files['sensors'])\n"
             "plots.plot_frame_with_points(frame0, sensors=sensors[:2], picked=picked[:2], "
             "title=f'{case}: first frame');"),
    ("md", "## The truth at mid-span and its spectrum\n"
           "Evaluation only: the pipeline never reads `truth.nc`. Dashed lines: the as-built FE "
           "model's vertical bending frequencies of this case."),
    ("code", "truth = cv.open_dataset(files['truth'])\nmodes = case_model(params).modes(20)\n"
             "fv = modes.frequency.values[modes.vertical_order.values > 0][:3]\n"
             "d = truth.displacement\nmid_bottom = node_number('bottom', 'near', 7); mid_top = node_number('top', 'near', 7)\n"
             "plots.plot_truth_midspan(truth, mid_bottom, fe_frequencies=fv, "
             "nperseg=min(512, truth.sizes['time']));"),
    ("md", "The forces are scaled so that the mid-span RMS is 1 mm and the top chord's "
           "lateral/vertical ratio 0.4 (SPEC §2), whatever the record length."),
    ("code", "# NBVAL_CHECK_OUTPUT\n"
             "rms_z = float(d.sel(node=mid_bottom, component='z').std())\n"
             "rms_y = float(d.sel(node=mid_top, component='y').std())\n"
             "print(f'RMS vertical at mid-span {1e3 * rms_z:.3f} mm, RMS lateral of the top chord "
             "{1e3 * rms_y:.3f} mm (ratio {rms_y / rms_z:.2f})')\n"
             "print('FE vertical modes [Hz]:', np.round(fv, 3))"),
]


NB01 = [
    ("md", "# 01 — DLT calibration\n\n"
           "The paper's §2.1 (Eq. 2–4): from the picked points and their *nominal* 3-D "
           "coordinates on two depth levels (y = 0 and y = 0.3937), the direct linear "
           "transformation gives the 3×4 projection matrix; padded with [0 0 0 1] it becomes "
           "the square S whose inverse maps (w u, w v, w, 1) back to (X, Y, Z, 1). The "
           "projective depth w of every point is listed explicitly."),
    ("code", 'case = "undamaged"\nprofile = "quick"', "parameters"),
    ("code", "import numpy as np\nfrom trussnb.stages import pipeline\nfrom trussnb.io.params import load_params\n\n"
             "params = load_params(case, profile)\ncal = pipeline.calibrate_case(params)\n"
             "table = cal[['projective_depth', 'reprojection_error', 'backprojection_error']]"
             ".to_dataframe().drop(columns=['node', 'role'], errors='ignore')\n"
             "table['backprojection_error'] *= 1e3\ntable.rename(columns={'projective_depth': "
             "'w [m]', 'reprojection_error': 'reprojection [px]', 'backprojection_error': "
             "'back-projection [mm]'}).round(3)"),
    ("code", "# NBVAL_CHECK_OUTPUT\n"
             "print('projection matrix (rows scaled so that w is the depth in metres):')\n"
             "print(np.array2string(cal.projection_matrix.values, precision=4, suppress_small=True))\n"
             "print(f\"RMS reprojection {np.sqrt(np.mean(cal.reprojection_error.values**2)):.3f} px, "
             "RMS back-projection {1e3 * np.sqrt(np.mean(cal.backprojection_error.values**2)):.3f} "
             "mm (Eq. 5 of the picked points)\")"),
]

NB02 = [
    ("md", "# 02 — GA refinement of the picked points\n\n"
           "The paper's Eq. 5: every picked coordinate may move within ±10 px (of a 1920-wide "
           "image); a GA (pymoo; population 200 and crossover rate 0.8 in the full profile) "
           "minimises the RMS physical error of the inverse projection. Because the data are "
           "synthetic we can also ask the question the GA cannot: are the refined points "
           "closer to the *true* projections? (Evaluation only, from `trussnb.evaluate.evaluation`.)"),
    ("code", 'case = "undamaged"\nprofile = "quick"', "parameters"),
    ("code", "import numpy as np\nfrom trussnb.evaluate import evaluation
from trussnb.synth import pbgm
from trussnb.stages import pipeline
from trussnb import plots\n"
             "from trussnb.io.params import load_params\nfrom trussnb.io.paths import case_dir\n"
             "from trussnb.io.video import VideoReader\n\n"
             "params = load_params(case, profile)\nref = pipeline.refine_case(params)"),
    ("code", "# NBVAL_CHECK_OUTPUT\n"
             "e0, e1 = 1e3 * ref.attrs['eq5_initial_m'], 1e3 * ref.attrs['eq5_final_m']\n"
             "print(f'Eq. 5: picked {e0:.4f} mm -> refined {e1:.1f} mm (lower: {e1 < e0}) after '\n"
             "      f\"{ref.sizes['generation']} generations\")"),
    ("code", "plots.plot_convergence(ref.eq5_best.values);"),
    ("md", "## Against the truth (evaluation only)"),
    ("code", "err = evaluation.point_errors(case_dir(case, profile), params, ref)\n"
             "closer = err.attrs['refined_rms_px'] < err.attrs['picked_rms_px']\n"
             "print(f\"RMS distance to the true projection: picked {err.attrs['picked_rms_px']:.3f} px, "
             "refined {err.attrs['refined_rms_px']:.3f} px -> refinement brings the points "
             "{'closer to' if closer else 'farther from'} the truth\")\n"
             "err[['picked_error', 'refined_error']].to_dataframe().round(3).T"),
    ("code", "with VideoReader(pbgm.case_video(case_dir(case, profile))) as v:\n"
             "    frame0 = v.read(0)\n"
             "plots.plot_refined_points(frame0, ref.point.values, ref.picked_uv.values, "
             "ref.refined_uv.values, err.true_uv.values, zoom=('S1', 'S5', 'S13', 'TF10'));"),
]


NB03 = [
    ("md", "# 03 — Tracking: the improved KLT and its two outlier filters\n\n"
           "The paper's §2.2 and Fig. 5(b, c): a fixed-size ROI around every GA-refined sensor "
           "point, minimum-eigenvalue (ME) or Harris (HA) features, pyramidal Lucas–Kanade "
           "against the first frame, lost tracks (OpenCV status or forward–backward error) left "
           "out, then the RMSE-band (Eq. 6–7) and SVD-similarity (Eq. 8–9) filters. The "
           "node's displacement is the mean of the kept tracks."),
    ("code", 'case = "undamaged"\nprofile = "quick"\ndetector = "ME"\nrmse_filter = True\n'
             'svd_filter = True', "parameters"),
    ("code", "import numpy as np\nimport pandas as pd\nfrom trussnb.evaluate import evaluation
from trussnb.synth import pbgm
from trussnb.stages import pipeline
from trussnb import plots\n"
             "from trussnb.io.params import load_params\nfrom trussnb.io.paths import case_dir\n"
             "from trussnb.io.video import VideoReader\n\n"
             "params = load_params(case, profile)\nfolder = case_dir(case, profile)\n"
             "ds = pipeline.track_case(params, detector=detector, rmse_filter=rmse_filter, "
             "svd_filter=svd_filter)\n"
             "print(ds.dropped_by.to_series().replace('', 'kept').value_counts().to_string())"),
    ("md", "## Features of one ROI (Fig. 5b)"),
    ("code", "with VideoReader(pbgm.case_video(folder)) as v:\n    frame0 = v.read(0)\n"
             "plots.plot_roi_features(frame0, ds, 'S5');"),
    ("md", "## Three settings against the truth (Fig. 5c; evaluation only)\n"
           "(1) the raw clicks with every feature, (2) the GA-refined points with every "
           "feature, (3) the refined points with the filtered features."),
    ("code", "runs = {\n"
             "    'picked, all features': pipeline.track_case(params, points='picked', "
             "rmse_filter=False, svd_filter=False, name='tracking_picked_all.nc', progress=False),\n"
             "    'refined, all features': pipeline.track_case(params, rmse_filter=False, "
             "svd_filter=False, name='tracking_refined_all.nc', progress=False),\n"
             "    'refined, filtered': ds,\n}\n"
             "errs = {k: evaluation.tracking_errors(folder, params, r) for k, r in runs.items()}\n"
             "table = pd.DataFrame({k: e.error_std.sel(axis='v').to_series() for k, e in errs.items()})\n"
             "table.loc['mean'] = table.mean()\n"
             "print('std over time of the vertical (v) pixel error per sensor [px]')\n"
             "table.round(4).T"),
    ("md", "## Harris features on the raw clicks (for Table 3's HA columns)\n"
           "The paper's tutorial baseline tracks Harris corners around the clicked points, "
           "without the filters; stage 04 needs it."),
    ("code", "ha = pipeline.track_case(params, points='picked', detector='HA', rmse_filter=False, "
             "svd_filter=False, name='tracking_ha_picked.nc', progress=False)\n"
             "print(f\"HA on the picked points: {int(ha.kept.sum())} of {ha.sizes['feature']} "
             "features kept\")"),
    ("code", "k = 'S5'\ntruth_v = errs['refined, filtered'].true_displacement.sel(point=k, axis='v').values\n"
             "plots.plot_track_comparison(ds.time.values, truth_v, {name: r.displacement_px.sel("
             "point=k, axis='v').values for name, r in runs.items()}, t_max=1.0);"),
]


NB04 = [
    ("md", "# 04 — Pixels to metres and the geometry / depth-interpolation optimisation\n\n"
           "The paper's §2.2 (Eq. 10–11), Table 2, Fig. 6 and Table 3. Methods: **TR** "
           "(homography to a fronto-parallel view of the near plane, then one pixel-to-metre "
           "factor from the captured span), **OPTTR** (that factor times a correction fitted on "
           "the undamaged case), **INV** (Eq. 4, each node with its own projective depth) and "
           "the **proposed** optimised INV (scale factors l_long, l_lat, l_ver and N_int "
           "depth-interpolation points found by a mixed-integer GA on Eq. 10 for the undamaged "
           "case, then frozen). Beyond the paper, **OPTME/MX** (`trussnb.method.expansion`): the "
           "sensors' 3-D motion as a combination of the nominal FE model's first K mode shapes, "
           "whose modal coordinates are fitted to all 32 pixel coordinates of a frame through "
           "the DLT's Jacobian — the mode shapes make the out-of-plane motion, which every "
           "single-camera conversion above reads as in-plane motion, observable; per-axis "
           "factors fitted on the same undamaged reference.\n\n"
           "**Error measure.** Per sensor node, the standard deviation over time of (estimated − "
           "true) displacement, for the longitudinal (x) and the vertical (z) component; a "
           "case's figure is the mean of these 2 × 16 values."),
    ("code", 'case = "undamaged"\nprofile = "quick"\nreoptimise = False', "parameters"),
    ("code", "import numpy as np\nimport pandas as pd\nfrom trussnb.io import conventions as cv"
             "evaluation, pipeline, plots\nfrom trussnb.io.params import load_params\n"
             "from trussnb.io.paths import case_dir\n\n"
             "params = load_params(case, profile)\nund = case_dir('undamaged', profile)\n"
             "if case == 'undamaged' or reoptimise or not (und / 'geometry_optimisation.nc').exists():\n"
             "    opt = pipeline.geometry_optimisation(load_params('undamaged', profile), und)\n"
             "else:\n    opt = cv.open_dataset(und / 'geometry_optimisation.nc')"),
    ("md", "## Table 2: initial and optimised parameters (undamaged case)"),
    ("code", "t2 = pd.DataFrame({'initial': list(opt.bay_initial.values) + [2, float(opt.error_initial)],\n"
             "                   'optimised': list(opt.bay_optimised.values) + [int(opt.n_int), "
             "float(opt.error_optimised)]},\n"
             "                  index=['longitudinal [m]', 'lateral [m]', 'vertical [m]', "
             "'depth interpolation points', 'error std [m]'])\n"
             "print(f'Eq. 10 optimum: l = {np.round(opt.scale_factor.values, 4)}, N_int = "
             "{int(opt.n_int)}')\nt2"),
    ("md", "The GA's optimum itself (l, N_int) is printed above; below, to the precision a "
           "test can rely on across machines, whether it lowered the error."),
    ("code", "# NBVAL_CHECK_OUTPUT\n"
             "e0, e1 = 1e4 * float(opt.error_initial), 1e4 * float(opt.error_optimised)\n"
             "print(f'error std of INV {e0:.3f}e-4 m -> optimised {e1:.2f}e-4 m (lower: {e1 < e0})')"),
    ("code", "plots.plot_convergence(opt.eq10_best.values, label='best Eq. 10');"),
    ("code", "plots.plot_node_errors(opt.node_error_initial.values, opt.node_error_optimised.values, "
             "opt.point.values);"),
    ("md", "## This case in metres, every method; its row of Table 3 (evaluation)\n"
           "The displacements are saved in `displacement.nc`; the errors against the truth "
           "(read only here, by `trussnb.evaluate.evaluation`) in `table3.nc`, which notebook 07 "
           "gathers for all cases."),
    ("code", "disp = pipeline.convert_case(params, opt)\n"
             "t3 = evaluation.table3(disp, case_dir(case, profile))\n"
             "cv.write_dataset(t3, case_dir(case, profile) / 'table3.nc')"),
    ("code", "# NBVAL_CHECK_OUTPUT\n"
             "print(f'{case}: error std [1e-4 m] per method')\n"
             "for m, e in zip(t3.conversion.values, t3.error_std.values):\n"
             "    # the proposed method's numbers come from a GA: fewer digits\n"
             "    print(f'  {m:<15} {1e4 * e:6.2f}' if m == 'proposed' else f'  {m:<15} {1e4 * e:6.3f}')"),
]


NB05 = [
    ("md", "# 05 — Modal identification\n\n"
           "The paper's §3.4–3.5, Table 4, Figs. 7–9: frequency-domain decomposition (Welch CSD "
           "of the 16 sensors' vertical displacement, Hann, 512-sample segments; SVD at every "
           "line), then a refined estimator below the bin. Picking is automatic and "
           "reproducible: in ±15 % bands around the *nominal* FE model's vertical modes, each "
           "line's singular vector (of the first two) that best matches the model's shape is "
           "followed, lines with MAC < 0.8 against it are dropped, and the highest smoothed "
           "peak is the mode — so a lateral–torsional neighbour, even a dominant one, is not "
           "taken for it. Frequency and damping come from EFDD on the spectrum projected onto "
           "the identified shape (the FSDD idea), with the bell down to 20 % of the peak, an "
           "AR(2) fit of its correlation function and the bell's own bias iterated out "
           "(`trussnb.method.modal_id`). The truth is analysed by the same estimator on the same "
           "samples (evaluation only).\n\n"
           "`long_record_s` > 0 adds a long truth-only record of the same ambient response "
           "(nothing rendered) to show the estimator converging on the FE exact frequencies."),
    ("code", 'case = "undamaged"\nprofile = "quick"\nlong_record_s = 0.0', "parameters"),
    ("code", "import numpy as np\nimport pandas as pd\nfrom trussnb.io import conventions as cv"
             "evaluation, pipeline, plots\nfrom trussnb.io.params import load_params\n"
             "from trussnb.io.paths import case_dir\n\nparams = load_params(case, profile)\n"
             "folder = case_dir(case, profile)\nn_seg = 512 if profile == 'full' else 128\n"
             "records = (1200, None) if profile == 'full' else (None,)\n"
             "modal = pipeline.identify_case(params, n_samples=records, nperseg=n_seg)\n"
             "t4 = evaluation.table4(params, folder, modal)\n"
             "cv.write_dataset(t4, folder / 'table4.nc')  # evaluation: camera vs truth vs FE\n"
             "table = pd.DataFrame({\n"
             "    'FE exact [Hz]': np.tile(t4.fe_frequency.values, t4.sizes['record']),\n"
             "    'truth FDD': t4.truth_frequency_fdd.values.ravel(),\n"
             "    'camera FDD': t4.camera_frequency_fdd.values.ravel(),\n"
             "    'truth EFDD': t4.truth_frequency_efdd.values.ravel(),\n"
             "    'camera EFDD': t4.camera_frequency_efdd.values.ravel(),\n"
             "    'MAC': t4.mac.values.ravel()},\n"
             "    index=pd.MultiIndex.from_product([t4.record.values, t4.mode.values], "
             "names=['record', 'mode']))\ntable.round(4)"),
    ("code", "# NBVAL_CHECK_OUTPUT\n"
             "w = t4.isel(record=-1)\n"
             "for k, m in enumerate(w.mode.values):\n"
             "    print(f'V{m}: FE {w.fe_frequency.values[k]:7.3f} Hz, camera FDD '\n"
             "          f'{w.camera_frequency_fdd.values[k]:7.3f} Hz (truth '\n"
             "          f'{w.truth_frequency_fdd.values[k]:7.3f}), MAC {w.mac.values[k]:.2f}')\n"
             "print(f'Eq. 12: smallest correlation {np.nanmin(t4.correlation.values):.2f}')"),
    ("md", "Camera against truth, per record and mode: same FDD bin, relative EFDD "
           "difference, MAC of the shapes, and the camera's MAC against the FE model."),
    ("code", "t4[['same_fdd_bin', 'efdd_difference', 'mac', 'mac_fe']].to_dataframe().round(4)"),
    ("md", "The same identification on the modal expansion's displacements (OPTME/MX, notebook "
           "04), whose vertical component is free of the out-of-plane motion the other "
           "conversions read into it — but lies in the span of the nominal model's shapes. "
           "Saved as `table4_mx.nc` (evaluation)."),
    ("code", "modal_mx = pipeline.identify_case(params, conversion='OPTME_MX', n_samples=records, "
             "nperseg=n_seg, write=False)\n"
             "t4_mx = evaluation.table4(params, folder, modal_mx)\n"
             "cv.write_dataset(t4_mx, folder / 'table4_mx.nc')\n"
             "pd.DataFrame({'MAC, proposed': t4.mac.values.ravel(), 'MAC, OPTME/MX': "
             "t4_mx.mac.values.ravel(),\n"
             "              'EFDD diff, proposed': t4.efdd_difference.values.ravel(),\n"
             "              'EFDD diff, OPTME/MX': t4_mx.efdd_difference.values.ravel()},\n"
             "             index=pd.MultiIndex.from_product([t4.record.values, t4.mode.values], "
             "names=['record', 'mode'])).round(4)"),
    ("code", "truth = cv.open_dataset(folder / 'truth.nc')\ndisp = cv.open_dataset(folder / "
             "'displacement.nc')\nnode = int(disp.node.values[1])\n"
             "plots.plot_psd_compare(disp.time.values, truth.displacement.sel(node=node, "
             "component='z').values, disp.displacement.sel(conversion='proposed', point='S2', "
             "component='z').values, label='of sensor S2', nperseg=n_seg, "
             "fe_frequencies=t4.fe_frequency.values);"),
    ("code", "rec = modal.record.values[-1]\nfrom trussnb.method.modal_id import identify_modes\n"
             "_, bands, ref = pipeline.fe_prior()\n"
             "y = truth.displacement.sel(node=disp.node.values, component='z').values\n"
             "ts = np.array([e.shape for e in identify_modes(y, modal.attrs['fs'], bands, "
             "nperseg=n_seg, reference_shapes=ref)])\n"
             "plots.plot_mode_shapes(ts, modal.shape.sel(record=rec).values, modal.point.values, "
             "title=f'{case}: truth vs camera', macs=t4.mac.sel(record=rec).values);"),
    ("md", "## Long records: does the refined estimator converge on the FE exact value?\n"
           "Error of EFDD against the as-built FE model's frequency, for growing lengths of one "
           "long truth record, with the random-error limit √(ζ / (2π f T)). The default forces "
           "are band-limited at 58 Hz, just above V3; a 100 Hz band shows what that edge costs."),
    ("code", "if long_record_s > 0:\n"
             "    from trussnb.evaluate.long_record import long_truth_record, record_convergence\n"
             "    T = [t for t in (30, 60, 150, 300, 600, 1200) if t <= long_record_s]\n"
             "    conv = [record_convergence(long_truth_record(params, duration_s=long_record_s, "
             "band_hz=b), durations=T) for b in (None, 100.0)]\n"
             "    plots.plot_record_convergence(conv, labels=['force band 58 Hz', "
             "'force band 100 Hz'])\n"
             "else:\n"
             "    print('long_record_s = 0: no long record (the full batch runs 600 s for the "
             "undamaged case and damage10)')"),
]


NB06 = [
    ("md", "# 06 — Digital twin tuning\n\n"
           "The paper's §4 (Eq. 13, Table 5, Figs. 10–11). The twin is the *nominal* FE model; "
           "the factors of E, G and ρ range over [0.95, 1.2] with step 1e-3 — all 251³ ≈ 15.8 "
           "million points — and Eq. 13 (equal weights: squared relative frequency error plus "
           "1 − MAC, first three vertical modes at the 16 sensors) is evaluated at every one, "
           "exactly, through the scaling λ(aE, cG, bρ) = (a/b) λ(E, (c/a) G, ρ) and a sweep over "
           "c/a. Only E/ρ and G/E are identifiable, so the result is a set of tied points."),
    ("code", 'case = "undamaged"\nprofile = "quick"', "parameters"),
    ("code", "import numpy as np\nimport pandas as pd\nfrom trussnb.io import conventions as cv"
             "pipeline, plots\nfrom trussnb.io.params import load_params\n"
             "from trussnb.io.paths import case_dir\n\nparams = load_params(case, profile)\n"
             "und = case_dir('undamaged', profile)\n"
             "if case == 'undamaged' or not (und / 'twin.nc').exists():\n"
             "    twin = pipeline.tune_twin(load_params('undamaged', profile), und)\n"
             "else:\n    twin = cv.open_dataset(und / 'twin.nc')\n"
             "a = twin.attrs"),
    ("code", "# NBVAL_CHECK_OUTPUT\n"
             "print(f\"optimum J = {a['J_optimum']:.4g}: E/rho factor "
             "{a['E_over_rho_factor']:.4f}, G/E factor {a['G_over_E_factor']:.4f}, "
             "{a['n_ties']} tied grid points; G factors within {100 * a['tolerance']:.0f} % of "
             "the optimum: {a['G_range_within_tolerance']}\")"),
    ("md", "## Table 5: initial and tuned twin"),
    ("code", "t5 = pd.DataFrame({'experiment [Hz]': twin.experiment_frequency.values,\n"
             "                   'initial [Hz]': twin.initial_frequency.values,\n"
             "                   'tuned [Hz]': twin.tuned_frequency.values,\n"
             "                   'initial MAC': twin.initial_mac.values, 'tuned MAC': "
             "twin.tuned_mac.values}, index=['mode 1', 'mode 2', 'mode 3'])\n"
             "print(f\"one tied point: E = {a['tuned_E_Pa'] / 1e9:.2f} GPa, G = "
             "{a['tuned_G_Pa'] / 1e9:.2f} GPa, rho = {a['tuned_rho']:.0f} kg/m3 "
             "(initial 18.5 GPa, 79.3 GPa, 8000 kg/m3)\")\nt5.round(4)"),
    ("code", "plots.plot_mode_shapes(twin.experiment_shape.values, twin.tuned_shape.values, "
             "twin.point.values, title='Fig. 10(b): identified vs tuned twin', "
             "macs=twin.tuned_mac.values, names=('identified (camera)', 'tuned twin'));"),
    ("md", "## This case's damaged twin against the truth and the camera (Fig. 11; evaluation)\n"
           "The tuned twin with this case's Table 1 damage, saved as `twin_damaged.nc`; "
           "notebook 07 shows all cases together."),
    ("code", "folder = case_dir(case, profile)\n"
             "if case == 'undamaged':\n"
             "    print('the undamaged case: the tuned twin above is its twin')\n"
             "else:\n"
             "    dt = pipeline.damaged_twin(params, twin)\n"
             "    cv.write_dataset(dt, folder / 'twin_damaged.nc', settings=params.to_dict())\n"
             "    t4 = cv.open_dataset(folder / 'table4.nc').isel(record=-1)\n"
             "    display(pd.DataFrame({'FE exact [Hz]': t4.fe_frequency.values,\n"
             "                          'truth EFDD [Hz]': t4.truth_frequency_efdd.values,\n"
             "                          'camera EFDD [Hz]': t4.camera_frequency_efdd.values,\n"
             "                          'damaged twin [Hz]': dt.frequency.values},\n"
             "                         index=['mode 1', 'mode 2', 'mode 3']).round(3))"),
]


NB07 = [
    ("md", "# 07 — Report: every case together\n\n"
           "Reads what notebooks 00–06 saved for each case (nothing is recomputed), combined "
           "along a `case` dimension with the damaged member and its stiffness reduction as "
           "coordinates (`trussnb.evaluate.report`), and puts the paper's numbers beside ours where the "
           "paper prints them (its Tables 3 and 4 list the undamaged case and damage cases 1–5 "
           "only). Run by the batch (`python -m trussnb batch`) after the cases."),
    ("code", 'profile = "quick"\ncases = None', "parameters"),
    ("code", "import json\nimport numpy as np\nimport pandas as pd\n"
             "from trussnb.evaluate import paper
from trussnb.synth import pbgm
from trussnb import plots
from trussnb.evaluate import report\nfrom trussnb.io.paths import profile_dir\n\n"
             "found = report.available_cases(profile, 'table4.nc', cases)\n"
             "summary = profile_dir(profile) / 'batch_summary.json'\n"
             "if summary.exists():\n"
             "    display(pd.DataFrame(json.loads(summary.read_text())).set_index('case')"
             "[['status', 'notebooks_run', 'seconds']])"),
    ("code", "# NBVAL_CHECK_OUTPUT\nprint(f\"{len(found)} case(s) with results ({profile} "
             "profile): {', '.join(found) or 'none'}\")"),
    ("md", "## Fig. 4: the eleven capture angles\n"
           "Frame 0 of every case's camera, rendered directly (undeformed)."),
    ("code", "plots.contact_sheet(pbgm.first_frames(profile));"),
    ("md", "## Table 2: geometry and depth-interpolation optimisation (undamaged case)"),
    ("code", "report.table2(profile)"),
    ("md", "## Table 3: displacement error std by method [1e-4 m]\n"
           "Per sensor node, the standard deviation over time of (estimated − true) "
           "displacement, x and z; a case's figure is the mean of the 32 values."),
    ("code", "t3 = report.table3_table(profile, found)\nt3.round(3)"),
    ("code", "m = t3.loc['mean']\n"
             "print(f\"proposed, mean over {len(t3) - 1} case(s): {m[('proposed', 'ours')]:.3f}e-4 m "
             "(paper, all 11 cases: {1e4 * paper.TABLE3_MEAN_PROPOSED:.3f}e-4 m); un-optimised "
             "INV {m[('OPTME/INV', 'ours')]:.3f}e-4 m, cut by "
             "{100 * (1 - m[('proposed', 'ours')] / m[('OPTME/INV', 'ours')]):.0f} % (paper: "
             "{100 * (1 - m[('proposed', 'paper')] / m[('OPTME/INV', 'paper')]):.0f} %)\")\n"
             "print(f\"modal expansion OPTME/MX (beyond the paper): {m[('OPTME/MX', 'ours')]:.3f}e-4 m, "
             "{100 * (1 - m[('OPTME/MX', 'ours')] / m[('OPTME/INV', 'ours')]):.0f} % below INV\")\n"
             "plots.plot_table3(t3);"),
    ("md", "## Table 4: modal properties, camera vs truth vs the FE model\n"
           "Same estimator on the same samples for camera and truth; the FE exact frequency is "
           "that of the case's as-built, damaged model. Paper's columns: its exact, identified "
           "and MAC."),
    ("code", "t4 = report.table4_table(profile, found)\nprint('record:', t4.attrs['record'])\n"
             "t4.round(3)"),
    ("md", "Measurement fidelity (camera vs truth, same estimator, same samples), counted over "
           "cases and records: same FDD bin, EFDD within 0.1 %, MAC at least 0.99."),
    ("code", "report.modal_targets(profile, found)"),
    ("md", "The same counts when the modal identification runs on the modal expansion's "
           "displacements (OPTME/MX; `table4_mx.nc`)."),
    ("code", "report.modal_targets(profile, found, name='table4_mx.nc')"),
    ("md", "## Fig. 9: correlation coefficients (Eq. 12) of every sensor in every case"),
    ("code", "rho = report.correlation(profile, found)\n"
             "print(f'smallest {float(rho.min()):.4f}, mean {float(rho.mean()):.4f} (paper: all '\n"
             "      'above 0.985)')\nplots.plot_correlation_heatmap(rho);"),
    ("md", "## Table 5: the digital twin before and after tuning"),
    ("code", "if (profile_dir(profile) / 'undamaged' / 'twin.nc').exists():\n"
             "    t5 = report.table5_table(profile)\n"
             "    print(f\"{t5.attrs['n_ties']} tied grid points: E/rho factor "
             "{t5.attrs['E_over_rho']:.4f}, G/E factor {t5.attrs['G_over_E']:.4f}\")\n"
             "    display(t5.round(4))\n"
             "else:\n    print('the undamaged case has no tuned twin (notebook 06) yet')"),
    ("md", "## Fig. 11: damaged twins against the truth and the camera"),
    ("code", "tw = report.damaged_twins(profile, found)\n"
             "if len(tw):\n"
             "    names = list(dict.fromkeys(tw.index.get_level_values('case')))\n"
             "    get = lambda col: tw[col].to_numpy().reshape(len(names), 3)\n"
             "    plots.plot_twin_comparison(names, get('truth EFDD [Hz]'), get('camera EFDD [Hz]'),\n"
             "                               get('damaged twin [Hz]'))\n"
             "    display(tw.round(3))\n"
             "else:\n    print('no damaged case has results yet')"),
]


def _checked(cell) -> bool:
    return cell.cell_type == "code" and CHECK in cell.source


def _keep_reference(nb, old_path: Path) -> None:
    """Carry over the stored outputs of unchanged checked cells."""
    if not old_path.exists():
        return
    old = {c.source: c for c in nbf.read(old_path, as_version=4).cells if _checked(c)}
    for c in nb.cells:
        o = old.get(c.source)  # by source: inserting cells elsewhere shifts the ids
        if _checked(c) and o is not None:
            c.outputs = o.outputs
            c.execution_count = o.execution_count


def _record_reference(paths: list[Path]) -> None:
    """Execute the notebooks in order (default parameters) and store the
    outputs of their checked cells."""
    import papermill as pm

    with tempfile.TemporaryDirectory(prefix="nbval-ref-") as tmp:
        os.environ["TRUSSNB_OUTPUTS"] = tmp
        for path in paths:
            done = Path(tmp) / path.name
            print("executing", path.name, flush=True)
            pm.execute_notebook(str(path), str(done), kernel_name="python3",
                                progress_bar=False, cwd=str(path.parent))
            ran = {c.id: c for c in nbf.read(done, as_version=4).cells}
            nb = nbf.read(path, as_version=4)
            for c in nb.cells:
                if _checked(c):
                    c.outputs = [o for o in ran[c.id].outputs if o.output_type == "stream"]
                    # nbval compares only cells stored as run
                    c.execution_count = ran[c.id].execution_count
            nbf.write(nb, path)


def main():
    out = ROOT / "notebooks"
    out.mkdir(exist_ok=True)
    written = []
    for name, cells in {"00_pbgm.ipynb": NB00, "01_calibration.ipynb": NB01,
                        "02_ga_refinement.ipynb": NB02, "03_tracking.ipynb": NB03,
                        "04_geometry_optimisation.ipynb": NB04,
                        "05_modal_id.ipynb": NB05, "06_twin_tuning.ipynb": NB06,
                        "07_report.ipynb": NB07}.items():
        nb = notebook(cells)
        _keep_reference(nb, out / name)
        nbf.write(nb, out / name)
        written.append(out / name)
        print("wrote", out / name)
    if "--reference" in sys.argv[1:]:
        _record_reference(written)


if __name__ == "__main__":
    main()

"""Write the stage notebooks (sources, no outputs) from the cell lists below.

    .venv/bin/python tools/make_notebooks.py

The .ipynb files under notebooks/ are the sources papermill executes; this
script keeps them tidy (tagged parameters cell, no outputs). Edit here or in
JupyterLab, then clear outputs before committing.
"""
from pathlib import Path

import nbformat as nbf

ROOT = Path(__file__).resolve().parents[1]


def notebook(cells):
    nb = nbf.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    for kind, src, *tags in cells:
        c = nbf.v4.new_markdown_cell(src) if kind == "md" else nbf.v4.new_code_cell(src)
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
             "from trussnb import conventions as cv, pbgm, plots\n"
             "from trussnb.fe import case_model\nfrom trussnb.structure import node_number\nfrom trussnb.params import load_params\n"
             "from trussnb.video import VideoReader\n\n"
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
    ("code", "truth = cv.read_dataset(files['truth'])\nmodes = case_model(params).modes(20)\n"
             "fv = modes.frequency.values[modes.vertical_order.values > 0][:3]\n"
             "d = truth.displacement\nmid_bottom = node_number('bottom', 'near', 7); mid_top = node_number('top', 'near', 7)\n"
             "rms_z = float(d.sel(node=mid_bottom, component='z').std())\n"
             "rms_y = float(d.sel(node=mid_top, component='y').std())\n"
             "print(f'RMS vertical at mid-span {1e3 * rms_z:.3f} mm, RMS lateral of the top chord "
             "{1e3 * rms_y:.3f} mm (ratio {rms_y / rms_z:.2f})')\n"
             "print('FE vertical modes [Hz]:', np.round(fv, 3))\n"
             "plots.plot_truth_midspan(truth, mid_bottom, fe_frequencies=fv, "
             "nperseg=min(512, truth.sizes['time']));"),
    ("md", "## All eleven capture angles (the paper's Fig. 4)\n"
           "Frame 0 of every case's camera, rendered directly (undeformed)."),
    ("code", "plots.contact_sheet(pbgm.first_frames(profile));"),
]


def main():
    out = ROOT / "notebooks"
    out.mkdir(exist_ok=True)
    for name, cells in {"00_pbgm.ipynb": NB00}.items():
        nbf.write(notebook(cells), out / name)
        print("wrote", out / name)


if __name__ == "__main__":
    main()

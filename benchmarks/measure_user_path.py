"""The user path's accuracy: its modes against the exact ones.

    .venv/bin/python benchmarks/measure_user_path.py FIELD_CASE_FOLDER [--profile full]
        [--work /tmp/user_path]

FIELD_CASE_FOLDER is a field-world case that stage 00 rendered (e.g.
``outputs/field/full/undamaged``). Its video and clicks become a user's files
(:func:`trussnb.synth.user_example.user_files_from_case`), ``new-case`` and the
batch (``--world user``) run on them in ``--work`` — the user path never sees the
truth — and then, after the fact, each exact vertical mode of the field world's own
model (OpenSeesPy, as built, with the case's damage) below the Nyquist frequency is
matched to the found mode whose vertical shape at the measurement points has the
largest MAC with it. Prints frequency error [%] and MAC per mode; target: within 1 %.
Beside it, the baseline a reader can judge it by: the Table 1 pipeline's own
``modal_id`` of the same case (FE prior, bands, the proposed conversion) when the
folder has one.
"""
from __future__ import annotations

import argparse
import csv
import os
from pathlib import Path

import numpy as np


def exact_vertical_modes(case: str, profile: str) -> tuple[np.ndarray, np.ndarray]:
    """The field world's exact vertical modes: frequencies [Hz] and z shapes (mode, node)."""
    from trussnb.io.params import load_params
    from trussnb.synth.opensees_truth import FieldModelOptions, build_field_model, field_modes
    from trussnb.synth.world import case_model

    p = load_params(case, profile, world="field")
    built = case_model(p, as_built=True)
    model = build_field_model(built.model.truss, e_factors=built.e_factors,
                              options=FieldModelOptions(youngs_modulus=built.E,
                                                        shear_modulus=built.G,
                                                        density=built.density))
    m = field_modes(model, 40)
    v = m.vertical_order.values > 0
    return m.frequency.values[v], m.shape.sel(dof="uz").values[v] if "uz" in m.dof.values \
        else m.shape.values[v][:, :, 2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--profile", default="full", choices=("quick", "full"))
    ap.add_argument("--work", default="/tmp/user_path")
    a = ap.parse_args()
    folder, work = Path(a.folder), Path(a.work)
    case = folder.name
    os.environ["TRUSSNB_OUTPUTS"] = str(work / "outputs")
    from trussnb.io import conventions as cv
    from trussnb.stages.user_case import new_case
    from trussnb.method.modal_id import mac
    from trussnb.run.batch import run_batch
    from trussnb.synth.user_example import user_files_from_case

    files = user_files_from_case(folder, work / "files")
    new_case("fieldexample", files["video"], files["control"], files["measurement"],
             fixed_points=files.get("fixed"), lens_target=files.get("lens"),
             readout_s=0.006, force=True)
    summaries, _, results = run_batch(["fieldexample"], a.profile, jobs=1, force=True,
                                      settings={"world.name": "user"}, progress=True)
    bad = [(r.notebook, r.error) for r in results if not r.ok]
    if bad:
        raise SystemExit(f"the user path failed: {bad}")
    out = work / "outputs" / "user" / a.profile / "fieldexample"
    modal = cv.open_dataset(out / "modal_id.nc").isel(record=-1)
    with open(folder / "sensor_points.csv", newline="") as fh:
        node_of = {r["label"]: int(r["node"]) for r in csv.DictReader(fh)}
    nodes = np.array([node_of[str(p)] for p in modal.point.values])
    f_exact, z_exact = exact_vertical_modes(case, a.profile)
    fs = float(modal.attrs["fs"])
    print(f"{case} ({a.profile}): {modal.sizes['mode']} modes found by the user path "
          f"(no bands, no prior): {np.round(modal.frequency_efdd.values, 3)} Hz")
    base = None
    if (folder / "modal_id.nc").exists():
        base = cv.open_dataset(folder / "modal_id.nc").isel(record=-1)
    print("vertical mode | exact [Hz] | user path [Hz] (err %, MAC) | Table 1 pipeline "
          "[Hz] (err %)")
    for k, (fe, ze) in enumerate(zip(f_exact, z_exact)):
        if fe >= fs / 2:
            break
        phi = ze[nodes - 1]
        macs = [mac(phi, np.nan_to_num(modal.shape.sel(mode=m).values))
                for m in modal.mode.values]
        j = int(np.argmax(macs))
        fu = float(modal.frequency_efdd.values[j])
        row = f"V{k + 1} | {fe:.3f} | {fu:.3f} ({100 * (fu / fe - 1):+.2f} %, {macs[j]:.3f})"
        if base is not None and k < base.sizes["mode"]:
            fb = float(base.frequency_efdd.values[k])
            row += f" | {fb:.3f} ({100 * (fb / fe - 1):+.2f} %)"
        print(row)


if __name__ == "__main__":
    main()

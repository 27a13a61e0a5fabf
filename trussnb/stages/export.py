"""Identified modes out to other modal tools: CSV, netCDF and the universal file format.

Written beside ``modal_id.nc`` (the netCDF, readable with xarray) for a user
case:

* ``modes.csv`` — one row per mode and record: frequency (FDD, EFDD) [Hz],
  damping [1] (with ``modal.method: ssi`` SSI-cov's frequency and damping too,
  NaN where SSI did not find the mode) and the shape at every measurement point
  (vertical, unit norm);
* ``modes.uff`` — universal file (I-DEAS UFF, ASCII, written with pyuff):
  dataset 15 (the points' nominal coordinates, node numbers 1 … n), dataset
  55 per mode (normal-mode shape, its frequency and damping — the case's
  estimate, :func:`trussnb.io.conventions.modal_estimate` —, the vertical
  component at each node) and dataset 58 per point (its measured vertical
  displacement against time) — readable by pyuff, MATLAB's and most modal
  tools' UFF readers.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

__all__ = ["MODES_CSV", "MODES_UFF", "export_modes", "write_uff"]

MODES_CSV = "modes.csv"
MODES_UFF = "modes.uff"


def export_modes(modal: xr.Dataset, displacement: xr.Dataset, folder, xyz=None
                 ) -> dict[str, Path]:
    """Write ``modes.csv`` and ``modes.uff`` of a ``modal_id`` dataset into ``folder``.

    Parameters
    ----------
    modal : xarray.Dataset
        Stage 05's result (``modal_id``).
    displacement : xarray.Dataset
        Stage 04's (``displacement``), for the points' time histories.
    folder : path
        Where to write.
    xyz : array_like, shape (point, 3), optional
        The points' nominal coordinates [m] (UFF dataset 15; zeros without).

    Returns
    -------
    dict
        ``{"csv": path, "uff": path}``.
    """
    folder = Path(folder)
    points = [str(p) for p in modal.point.values]
    ssi = "frequency_ssi" in modal
    rows = ["record,mode,frequency_fdd_hz,frequency_efdd_hz,damping,"
            + ("frequency_ssi_hz,damping_ssi," if ssi else "") + ",".join(points)]
    for r in modal.record.values:
        for m in modal.mode.values:
            sel = modal.sel(record=r, mode=m)
            shape = ",".join(f"{v:.6f}" for v in sel.shape.values)
            more = (f"{float(sel.frequency_ssi):.6f},{float(sel.damping_ssi):.6f},"
                    if ssi else "")
            rows.append(f"{r},{int(m)},{float(sel.frequency_fdd):.6f},"
                        f"{float(sel.frequency_efdd):.6f},{float(sel.damping_efdd):.6f},"
                        f"{more}{shape}")
    csv_path = folder / MODES_CSV
    csv_path.write_text("\n".join(rows) + "\n")
    uff_path = write_uff(modal.isel(record=-1), displacement, folder / MODES_UFF, xyz=xyz)
    return {"csv": csv_path, "uff": uff_path}


def write_uff(modal: xr.Dataset, displacement: xr.Dataset, path, xyz=None) -> Path:
    """Universal file of one record's modes: datasets 15, 55 (one per mode) and 58
    (one per point); see the module docstring.

    Parameters
    ----------
    modal : xarray.Dataset
        One record of ``modal_id`` (no ``record`` dimension).
    displacement : xarray.Dataset
        ``displacement``; its conversion ``modal.attrs["conversion"]`` is written.
    path : path
        The file (replaced).
    xyz : array_like, shape (point, 3), optional
        The points' nominal coordinates [m].

    Returns
    -------
    Path
    """
    import pyuff

    path = Path(path)
    if path.exists():
        path.unlink()
    points = [str(p) for p in modal.point.values]
    nodes = np.arange(1, len(points) + 1)
    d = displacement.sel(conversion=modal.attrs["conversion"])
    xyz0 = np.zeros((len(points), 3)) if xyz is None else np.asarray(xyz, float)
    zeros = np.zeros(len(nodes), int)
    sets = [pyuff.prepare_15(node_nums=nodes, def_cs=zeros, disp_cs=zeros,
                             color=np.ones(len(nodes), int),
                             x=xyz0[:, 0], y=xyz0[:, 1], z=xyz0[:, 2])]
    from trussnb.io.conventions import modal_estimate

    by = "estimate" if "frequency_estimate" in modal.variables else "EFDD"
    for m in modal.mode.values:
        sel = modal.sel(mode=m)
        shape = np.nan_to_num(np.asarray(sel.shape.values, float))
        f_m, z_m = float(modal_estimate(sel)), float(modal_estimate(sel, "damping"))
        sets.append(pyuff.prepare_55(
            model_type=1, id1=f"mode {int(m)}", id2=f"{by} {f_m:.4f} Hz",
            id3="trussnb", id4="NONE", id5="NONE", analysis_type=2, data_ch=2,
            spec_data_type=8, data_type=2, n_data_per_node=3, load_case=1,
            mode_n=int(m), freq=f_m, modal_m=0.0,
            modal_damp_vis=z_m, modal_damp_his=0.0,
            node_nums=nodes, r1=np.zeros(len(nodes)), r2=np.zeros(len(nodes)), r3=shape))
    t = np.asarray(d.time.values, float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    for k, p in enumerate(points):
        z = np.asarray(d.displacement.sel(point=p, component="z").values, float)
        sets.append(pyuff.prepare_58(
            id1=f"{p} vertical displacement", id2="trussnb", id3="NONE", id4="NONE",
            id5="NONE", func_type=1, rsp_node=int(nodes[k]), rsp_dir=3, ref_node=0,
            ref_dir=0, ord_data_type=4, num_pts=len(z), abscissa_spacing=1,
            abscissa_min=float(t[0]), abscissa_inc=dt, abscissa_spec_data_type=17,
            abscissa_len_unit_exp=0, abscissa_force_unit_exp=0, abscissa_temp_unit_exp=0,
            abscissa_axis_units_lab="s", ordinate_spec_data_type=8, ordinate_len_unit_exp=1,
            ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0, ordinate_axis_units_lab="m",
            orddenom_spec_data_type=0, orddenom_len_unit_exp=0, orddenom_force_unit_exp=0,
            orddenom_temp_unit_exp=0, orddenom_axis_units_lab="NONE",
            z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
            z_axis_temp_unit_exp=0, z_axis_axis_units_lab="NONE", z_axis_value=0.0,
            load_case_id=0, ver_num=0, rsp_ent_name=p[:10], ref_ent_name="NONE",
            data=z, x=t))
    pyuff.UFF(str(path)).write_sets(sets, mode="add")
    return path

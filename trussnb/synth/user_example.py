"""A field-world case's files as a user would have them.

The worked example of the README treats a rendered field-world case as if it were
a user's own bridge: its video, the clicks of its sensors and calibration nodes
with their nominal coordinates, its clicked static points and its checkerboard
video — never its truth. :func:`user_files_from_case` writes them in the user
formats of :mod:`trussnb.stages.user_case`.
"""
from __future__ import annotations

import csv
import shutil
from pathlib import Path

from trussnb.io.case import FILES, case_video

__all__ = ["user_files_from_case"]

_COLS = ("label", "u", "v", "X", "Y", "Z")
_COLS_NODE = ("label", "u", "v", "X", "Y", "Z", "node")


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _write(path: Path, rows, cols=_COLS) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        w.writerows([[r[c] for c in cols] for r in rows])


def user_files_from_case(case_folder, out) -> dict[str, Path]:
    """Write a rendered case's user-side files into ``out``.

    * ``bridge.<ext>`` — the video;
    * ``measurement.csv`` — the sensors as clicked, with nominal X, Y, Z and
      their node of the SPEC truss's structure file
      (``params/structures/spec_truss.yaml``);
    * ``control.csv`` — the sensors and the calibration nodes that are not
      sensors (the far plane), as clicked, with nominal X, Y, Z and their node;
    * ``static.csv`` and ``checkerboard.avi`` — the static points and the lens
      target, when the case has them (the field world's);
    * ``sensors.csv`` — the contact sensors' records on their own clock
      (``time,<label>:<direction>``), when the case has them (the field world's
      undamaged case: its LVDTs, what a site's logger writes — not the truth).

    Parameters
    ----------
    case_folder : path
        A case folder that stage 00 wrote.
    out : path
        Where to write (made if missing).

    Returns
    -------
    dict
        ``video``, ``control``, ``measurement`` and, when present, ``fixed``,
        ``lens`` and ``sensors`` → path.
    """
    src, out = Path(case_folder), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sens = _rows(src / FILES["sensor_points"])
    pick = _rows(src / FILES["picked_points"])
    nodes = {r["node"] for r in sens}
    video = case_video(src)
    files = {"video": out / f"bridge{video.suffix}", "control": out / "control.csv",
             "measurement": out / "measurement.csv"}
    shutil.copy2(video, files["video"])
    _write(files["measurement"], sens, _COLS_NODE)
    _write(files["control"], sens + [r for r in pick if r["node"] not in nodes], _COLS_NODE)
    if (src / FILES["fixed_points"]).exists():
        files["fixed"] = out / "static.csv"
        shutil.copy2(src / FILES["fixed_points"], files["fixed"])
    if (src / FILES["lens_target"]).exists():
        files["lens"] = out / "checkerboard.avi"
        shutil.copy2(src / FILES["lens_target"], files["lens"])
    ref_path = src / FILES["reference_displacement"]
    if ref_path.exists():
        from trussnb.io.conventions import open_dataset

        ref = open_dataset(ref_path)
        if "sensor_time" in ref.dims and "displacement" in ref:   # contact sensors
            label = {int(r["node"]): r["label"] for r in sens}
            files["sensors"] = out / "sensors.csv"
            cols = [f"{label[int(n)]}:{d}" for n, d in zip(ref.node.values,
                                                           ref.direction.values)]
            with open(files["sensors"], "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["time", *cols])
                for t, row in zip(ref.sensor_time.values, ref.displacement.values):
                    w.writerow([f"{t:.6f}", *(f"{x:.9e}" for x in row)])
    return files

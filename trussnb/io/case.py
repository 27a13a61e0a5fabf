"""The case folder: the one place that names its files, and one points-CSV reader.

A case folder (``outputs/<case>`` for the full profile, ``outputs/quick/<case>``
for quick; :func:`trussnb.io.paths.case_dir`) holds what stage 00 made or a
user brought (video, clicked points, the reference sensors' record) and one
dataset per later stage. Every other module asks for a file by its *key*
(:data:`FILES`), never by a literal name; which stage writes and reads each
key is :data:`trussnb.stages.table.STAGES`.
"""
from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["FILES", "USER_FILES", "USER_INPUTS", "EVALUATION_ONLY", "CaseError", "case_file", "case_video", "read_points", "point_rois",
           "PointsTable", "read_csv_text", "separator_hint"]

#: Dataset key -> file name in the case folder.
FILES: dict[str, str] = {
    # stage 00 (the synthetic world) or the user
    "picked_points": "picked_points.csv",      # calibration nodes as clicked, nominal X, Y, Z
    "sensor_points": "sensor_points.csv",      # sensors S1-S16 as clicked, nominal X, Y, Z
    "fixed_points": "fixed_points.csv",        # optional, the user's: static scene points
                                               # (field world: clicked by stage 00)
    "lens_target": "lens_target.avi",          # optional, the user's: a checkerboard filmed
                                               # with the case's camera (field: stage 00)
    "rois": "rois.csv",                        # optional, the user's: a measurement point's
                                               # own tracking ROI (label,u,v,width,height)
    "reference_displacement": "reference_displacement.nc",  # the reference case's sensors
    "truth": "truth.nc",                       # evaluation only
    "truth_camera": "truth_camera.json",       # evaluation only
    "truth_modes": "truth_modes.nc",           # evaluation only: the truth's model's modes
    "manifest": "manifest.json",               # written last by stage 00
    # the measurement stages
    "calibration": "calibration.nc",
    "ga_refinement": "ga_refinement.nc",
    "tracking": "tracking.nc",
    "tracking_ha_picked": "tracking_ha_picked.nc",
    "tracking_picked_all": "tracking_picked_all.nc",
    "tracking_refined_all": "tracking_refined_all.nc",
    "geometry_optimisation": "geometry_optimisation.nc",
    "displacement": "displacement.nc",
    "modal_id": "modal_id.nc",
    "twin": "twin.nc",
    "damage": "damage.nc",                     # detection and localisation
    # evaluation against the truth
    "table3": "table3.nc",
    "table4": "table4.nc",
    "table4_mx": "table4_mx.nc",
    "twin_damaged": "twin_damaged.nc",
}
#: Optional inputs a user puts in the case folder; no measurement stage writes them (in
#: the field world, stage 00 writes the synthetic user's clicks on the static scene).
USER_INPUTS = ("fixed_points", "lens_target", "rois")
#: A user case's input folder (``<outputs>/user/cases/<case>``): its files
#: besides the video and the lens target, whose suffixes vary.
USER_FILES = {"params": "case.yaml", "control_points": "control_points.csv",
              "measurement_points": "measurement_points.csv",
              "fixed_points": FILES["fixed_points"], "structure": "structure.yaml",
              "reference_sensors": "reference_sensors.csv", "rois": FILES["rois"]}
#: The keys only evaluation code may open.
EVALUATION_ONLY = ("truth", "truth_camera", "truth_modes")
#: The video's stem; its suffix follows the codec (``video.avi`` for MJPG).
VIDEO_STEM = "video"


class CaseError(ValueError):
    """A case-folder input is missing or malformed; the message names the file."""


def case_file(folder: str | os.PathLike, key: str) -> Path:
    """Path of dataset ``key`` (:data:`FILES`) in a case folder.

    Parameters
    ----------
    folder : path-like
        The case folder.
    key : str
        A key of :data:`FILES`; ``"video"`` is the folder's video
        (:func:`case_video`).

    Returns
    -------
    Path
        ``folder / FILES[key]`` (whether it exists or not), or the video found.

    Raises
    ------
    KeyError
        ``key`` is not a case-folder dataset (lists the keys).
    """
    if key == "video":
        return case_video(folder)
    try:
        return Path(folder) / FILES[key]
    except KeyError:
        raise KeyError(f"no case-folder dataset {key!r}; known: {', '.join(FILES)}") from None


def case_video(folder: str | os.PathLike, video_file: str = "", *,
               root: str | os.PathLike | None = None, case: str | None = None) -> Path:
    """The video a case's stages read.

    Parameters
    ----------
    folder : path
        The case folder; its ``video.*`` is the rendered one.
    video_file : str
        The params' ``video.file``: "" for the case folder's video, else a
        path (absolute, or relative to ``root``) of another video of the
        same scene, which must exist.
    root : path, optional
        Base of a relative ``video_file`` (the project folder by default).
    case : str, optional
        The case's name, to start the error message with.

    Returns
    -------
    Path
        The named video, or the first (sorted) ``video.*`` of the folder.

    Raises
    ------
    trussnb.io.video.VideoError
        The named video does not exist, or the folder has no video.
    """
    from trussnb.io.paths import PROJ_ROOT
    from trussnb.io.video import VideoError

    who = f"{case}: " if case else ""
    if video_file:
        path = Path(video_file).expanduser()
        path = path if path.is_absolute() else Path(root or PROJ_ROOT) / path
        if not path.is_file():
            raise VideoError(f"{who}video.file {video_file!r} does not exist (looked for "
                             f"{path})")
        return path
    vids = sorted(Path(folder).glob(f"{VIDEO_STEM}.*"))
    if not vids:
        raise VideoError(f"{who}no video in {folder}: run stage 00 (notebook 00_pbgm) first")
    return vids[0]


def read_csv_text(path: str | os.PathLike) -> str:
    """The text of a CSV file, a UTF-8 byte-order mark (as spreadsheet programs write
    it) removed.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    str
        Its text, decoded as UTF-8 (``utf-8-sig``).

    Raises
    ------
    CaseError
        The file is not UTF-8 text (e.g. UTF-16, "Unicode text" of a spreadsheet);
        the message names it.
    """
    path = Path(path)
    raw = path.read_bytes()
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise CaseError(f"{path}: the file is UTF-16 text; save it as CSV in UTF-8 "
                        f"(comma-separated)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise CaseError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); save it "
                        f"as CSV in UTF-8 (comma-separated)") from None


def separator_hint(header: Sequence[str]) -> str:
    """A hint for a header read with ',' that holds ';' or tabs (a CSV written with
    another separator, as spreadsheets in many locales do); "" if none applies.

    Parameters
    ----------
    header : sequence of str
        The header's fields as split at ','.

    Returns
    -------
    str
        The hint, to append to an error message (it starts with ``"; "``), or "".
    """
    text = ",".join(header)
    for sep, name in ((";", "';'"), ("\t", "tab")):
        if sep in text:
            return (f"; the file looks like {name}-separated (header {text!r}): the columns "
                    f"must be separated by ',' (and decimals written with '.')")
    return ""


class PointsTable:
    """Rows of a points CSV: ``label`` and ``u, v`` [px], optionally
    ``X, Y, Z`` [m] and ``node``.

    Attributes
    ----------
    labels : list of str, (n,)
    uv : ndarray, (n, 2) [px], (u column, v row)
    xyz : ndarray, (n, 3) [m] or None when the file has no X, Y, Z
    nodes : ndarray of int, (n,) or None when the file has no node column
    """

    def __init__(self, labels, uv, xyz, nodes):
        self.labels, self.uv, self.xyz, self.nodes = labels, uv, xyz, nodes

    def __len__(self) -> int:
        return len(self.labels)


def read_points(path: str | os.PathLike, *, require: Sequence[str] = ("label", "u", "v")
                ) -> PointsTable:
    """Read a points CSV (header row; more columns allowed).

    Parameters
    ----------
    path : path
        ``label,u,v[,X,Y,Z][,node]``: pixel positions, nominal coordinates
        [m] and the structure's node numbers.
    require : columns that must be present (e.g. ``("label", "u", "v",
        "X", "Y", "Z")`` for calibration points).

    Returns
    -------
    PointsTable

    Raises
    ------
    CaseError
        Missing file or column (with a hint for a ';'-separated file), no rows, a
        repeated label, a non-numeric value, a file that is not UTF-8 text. A
        UTF-8 byte-order mark is ignored.
    """
    path = Path(path)
    if not path.exists():
        raise CaseError(f"points file not found: {path}")
    reader = csv.DictReader(io.StringIO(read_csv_text(path), newline=""))
    cols = [c.strip() for c in (reader.fieldnames or [])]   # "label, u, v" reads too
    reader.fieldnames = cols
    rows = [{k: (v.strip() if isinstance(v, str) else v) for k, v in r.items()}
            for r in reader]
    missing = [c for c in require if c not in cols]
    if not cols or missing:
        raise CaseError(f"{path}: needs a header with columns {','.join(require)}"
                        + (f" (missing {', '.join(missing)})" if missing and cols else "")
                        + separator_hint(cols))
    if not rows:
        raise CaseError(f"{path}: has a header ({','.join(cols)}) but no rows of points")
    labels = [r["label"] for r in rows]
    dup = sorted({lab for lab in labels if labels.count(lab) > 1})
    if dup:
        raise CaseError(f"{path}: labels must be unique; repeated: {', '.join(dup)}")

    def numbers(names, kind=float):
        try:
            return np.array([[kind(r[c]) for c in names] for r in rows])
        except (TypeError, ValueError) as exc:
            raise CaseError(f"{path}: columns {','.join(names)} must be numbers ({exc})") from None
    uv = numbers(("u", "v"))
    xyz = numbers(("X", "Y", "Z")) if {"X", "Y", "Z"} <= set(cols) else None
    nodes = numbers(("node",), int)[:, 0] if "node" in cols else None
    return PointsTable(labels, uv, xyz, nodes)


def point_rois(path: str | os.PathLike, labels: Sequence[str], uv) -> dict[str, tuple]:
    """The user's ROI rectangles (``rois.csv``: ``label,u,v,width,height`` [px], the
    picking widget's; u, v the centre), each given to the measurement point inside it.

    Parameters
    ----------
    path : path
        The ROI file.
    labels : sequence of str
        The measurement points.
    uv : array_like, shape (n, 2)
        Their pixel positions [px].

    Returns
    -------
    dict
        point label → (u0, v0, u1, v1) [px].

    Raises
    ------
    CaseError
        A width or height below 5 px, an ROI holding no measurement point or
        several, or a point inside two ROIs (each named).
    """
    t = read_points(path, require=("label", "u", "v", "width", "height"))
    rows = [{k.strip(): v for k, v in r.items()}
            for r in csv.DictReader(io.StringIO(read_csv_text(path), newline=""))]
    try:
        size = np.array([[float(r["width"]), float(r["height"])] for r in rows])
    except ValueError as exc:
        raise CaseError(f"{path}: a width or height is not a number ({exc})") from None
    uv = np.asarray(uv, float).reshape(-1, 2)
    out: dict[str, tuple] = {}
    for lab, (cu, cv_), (w, h) in zip(t.labels, t.uv, size):
        if not (w >= 5 and h >= 5):
            raise CaseError(f"{path}: ROI {lab} is {w:g}×{h:g} px; at least 5×5")
        rect = (cu - w / 2, cv_ - h / 2, cu + w / 2, cv_ + h / 2)
        inside = [p for p, (u, v) in zip(labels, uv)
                  if rect[0] <= u <= rect[2] and rect[1] <= v <= rect[3]]
        if len(inside) != 1:
            raise CaseError(f"{path}: ROI {lab} holds {len(inside)} measurement points "
                            f"({', '.join(inside) or 'none'}); an ROI is one point's")
        if inside[0] in out:
            raise CaseError(f"{path}: measurement point {inside[0]} is in two ROIs")
        out[inside[0]] = rect
    return out

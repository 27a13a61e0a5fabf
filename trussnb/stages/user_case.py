"""A user's own case: their video and points, no truth anywhere (issue 17, item 1).

``python -m trussnb new-case NAME --video VIDEO --control-points C.csv
--measurement-points M.csv [--fixed-points F.csv] [--lens-target T.mp4]``
checks every input, then makes the case's input folder
``<outputs>/user/cases/NAME/`` (:func:`trussnb.io.params.user_cases_dir`)
holding

* ``case.yaml`` — its parameters (world ``user``; any key of
  ``params/defaults.yaml`` may be set here, e.g. ``compensation.readout_s``);
* the video (``video.<ext>``) and the point files below, as given;
* optionally ``fixed_points.csv`` and ``lens_target.<ext>``.

The batch (``python -m trussnb batch --world user --cases NAME``) runs the
stage notebooks on it, its results in ``<outputs>/user/<profile>/NAME/``.
Stage 00 there is :func:`import_case`: the inputs checked again and put in the
pipeline's form — nothing rendered, no truth written.

Input files (CSV with a header row; more columns allowed)
---------------------------------------------------------
``control_points.csv``: ``label,u,v,X,Y,Z``
    Points with known 3-D coordinates [m] and their clicked pixel position
    (u column, v row, [px]) in the video's first frame. At least 6, not all
    on one plane (Eq. 2's DLT needs two depth levels), inside the frame.
``measurement_points.csv``: ``label,u,v,X,Y,Z``
    The points whose motion is measured (at least 3, for modal
    identification), with their nominal coordinates [m] (their depth fixes
    Eq. 4's inverse projection). A label in both files must have the same
    pixel and coordinates in both (the point is clicked once).
``fixed_points.csv``: ``label,u,v``
    Static scene points (camera-motion compensation, issue 16).
``rois.csv`` (``--rois``): ``label,u,v,width,height``
    ROI rectangles [px] (centre, size; the picking widget's): each holds one
    measurement point, whose KLT features stage 03 then detects inside it
    instead of the ``tracking.roi_size_px`` square centred on the point.
``structure.yaml`` (``--structure``)
    The structure (:mod:`trussnb.model.structure_file`); the point files may
    then give a ``node`` column instead of X, Y, Z, stage 05 pairs every
    found mode with the structure's FE mode most like it, and stage 06 tunes
    its twin (Eq. 13).
``reference_sensors.csv`` (``--reference-sensors``): ``time,<label>:<x|y|z>,…``
    Contact sensors' displacement records [m] on their own clock (``time``
    [s], increasing), one column per sensor, named by the measurement point it
    is on and its direction (e.g. ``M4:z``). They are the reference of Eq. 10:
    stage 04 then fits the inverse projection's geometry (the proposed method,
    Eqs. 10–11) on them, the clock offset and drift first
    (:func:`trussnb.method.conversion.fit_reference_clock`).
``case.yaml``'s ``case.baseline`` (``--baseline``)
    The first (undamaged) visit of the same structure, a user case that has
    run: this visit reuses its geometry optimum (stage 04) and its twin
    (stage 06), and stage 06 shows how the modes moved from it.

Axes: Z is vertical (modal identification uses the vertical motion); X and Y
are the structure's longitudinal and lateral axes, in the user's own frame.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trussnb.io.case import FILES, USER_FILES, VIDEO_STEM, CaseError, read_points

__all__ = ["USER_FILES", "MIN_CONTROL_POINTS", "MIN_MEASUREMENT_POINTS", "check_user_inputs",
           "new_case", "import_case", "user_input_dir", "read_reference_sensors",
           "ReferenceSensors"]

#: Eq. 2: 11 unknowns of the DLT, two equations per point; 6 points, not coplanar.
MIN_CONTROL_POINTS = 6
#: A mode shape needs a few points; FDD needs at least 3 channels to tell modes apart.
MIN_MEASUREMENT_POINTS = 3
_COPLANAR_RATIO = 1e-3          # smallest / largest spread of the control points


def user_input_dir(name: str) -> Path:
    """The input folder of user case ``name``."""
    from trussnb.io.params import user_cases_dir

    return user_cases_dir() / name


def _check_name(name: str) -> None:
    from trussnb.io.params import CASES, PROFILES, USER_CASE_NAME

    if not USER_CASE_NAME.match(name):
        raise CaseError(f"case name {name!r}: use a letter first, then letters, digits, '_' "
                        f"or '-' (at most 64)")
    if name in CASES or name in PROFILES or name == "cases":
        raise CaseError(f"case name {name!r} is taken (Table 1's cases, the profiles and "
                        f"'cases' are reserved)")


def _in_frame(path, labels, uv, size) -> None:
    w, h = size
    bad = [lab for lab, (u, v) in zip(labels, uv) if not (0 <= u <= w - 1 and 0 <= v <= h - 1)]
    if bad:
        raise CaseError(f"{path}: points outside the {w}×{h} frame: {', '.join(bad)}")


def _finite(path, labels, arr, what) -> None:
    bad = [lab for lab, row in zip(labels, arr) if not np.isfinite(row).all()]
    if bad:
        raise CaseError(f"{path}: {what} not finite for {', '.join(bad)}")


def _with_nodes(path, table, structure):
    """Fill X, Y, Z from the structure's nodes where the CSV gives a ``node`` column."""
    if table.nodes is None:
        if table.xyz is None:
            raise CaseError(f"{path}: needs columns X,Y,Z (or node, with a structure file)")
        return table
    if structure is None:
        raise CaseError(f"{path}: a node column needs the structure file (--structure)")
    n = len(structure.xyz)
    bad = [f"{lab} (node {k})" for lab, k in zip(table.labels, table.nodes) if not 1 <= k <= n]
    if bad:
        raise CaseError(f"{path}: nodes that do not exist in {structure.path} (nodes 1 … {n}): "
                        f"{', '.join(bad)}")
    xyz = structure.xyz[np.asarray(table.nodes) - 1]
    if table.xyz is not None:
        off = [lab for lab, a, b in zip(table.labels, table.xyz, xyz) if np.abs(a - b).max() > 1e-3]
        if off:
            raise CaseError(f"{path}: X, Y, Z differ from the structure's node by more than "
                            f"1 mm for {', '.join(off)}")
    table.xyz = xyz
    return table


@dataclass(frozen=True)
class ReferenceSensors:
    """Contact sensors' records as read from ``reference_sensors.csv``.

    Parameters
    ----------
    time : ndarray, shape (n,)
        The sensors' clock [s], increasing.
    labels : list of str
        The measurement point each sensor is on.
    directions : list of str
        Its direction, "x", "y" or "z".
    displacement : ndarray, shape (n, n_sensors)
        The records [m].
    """

    time: np.ndarray
    labels: list
    directions: list
    displacement: np.ndarray


#: The fewest samples a reference record may have (the clock fit needs a record).
MIN_REFERENCE_SAMPLES = 10


def read_reference_sensors(path, measurement_labels) -> ReferenceSensors:
    """Read and check ``reference_sensors.csv`` (module docstring).

    Raises
    ------
    CaseError
        No ``time`` column, a column not named ``<label>:<x|y|z>``, a label that is
        not a measurement point, a sensor given twice, a time axis that does not
        increase, a value that is not finite, or fewer than 10 samples (each named).
    """
    import csv

    path = Path(path)
    if not path.is_file():
        raise CaseError(f"reference sensors file not found: {path}")
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    if not rows:
        raise CaseError(f"{path}: empty")
    head = [c.strip() for c in rows[0]]
    if not head or head[0] != "time":
        raise CaseError(f"{path}: the first column must be 'time' [s], got {head[:1]}")
    labels, dirs = [], []
    known = set(measurement_labels)
    for col in head[1:]:
        lab, sep, d = col.rpartition(":")
        if not sep or d not in ("x", "y", "z") or not lab:
            raise CaseError(f"{path}: column {col!r} is not '<label>:<x|y|z>' (e.g. 'M4:z')")
        if lab not in known:
            raise CaseError(f"{path}: column {col!r}: {lab!r} is not a measurement point "
                            f"(they are {', '.join(sorted(known))})")
        if (lab, d) in zip(labels, dirs):
            raise CaseError(f"{path}: sensor {col!r} given twice")
        labels.append(lab)
        dirs.append(d)
    if not labels:
        raise CaseError(f"{path}: no sensor column besides 'time'")
    try:
        data = np.array([[float(c) for c in r] for r in rows[1:]], float)
    except ValueError as exc:
        raise CaseError(f"{path}: a value is not a number ({exc})") from None
    if data.ndim != 2 or data.shape[1] != len(head):
        raise CaseError(f"{path}: every row needs {len(head)} values")
    if len(data) < MIN_REFERENCE_SAMPLES:
        raise CaseError(f"{path}: {len(data)} samples; at least {MIN_REFERENCE_SAMPLES}")
    bad = [head[k] for k in range(data.shape[1]) if not np.isfinite(data[:, k]).all()]
    if bad:
        raise CaseError(f"{path}: values not finite in {', '.join(bad)}")
    if not np.all(np.diff(data[:, 0]) > 0):
        k = int(np.flatnonzero(np.diff(data[:, 0]) <= 0)[0])
        raise CaseError(f"{path}: time does not increase at row {k + 3} "
                        f"({data[k, 0]} then {data[k + 1, 0]})")
    return ReferenceSensors(data[:, 0], labels, dirs, data[:, 1:])


def check_user_inputs(video, control_points, measurement_points, fixed_points=None,
                      structure=None, reference_sensors=None, rois=None) -> dict:
    """Every check of a user case's inputs, before anything is written.

    Parameters
    ----------
    video : path
        The video (anything OpenCV reads).
    control_points, measurement_points : path
        The CSVs of the module docstring.
    fixed_points : path, optional
        Static scene points.
    structure : path, optional
        A structure file (:mod:`trussnb.model.structure_file`); the point files
        may then give a ``node`` column instead of (or besides) X, Y, Z.

    Returns
    -------
    dict
        ``size`` (width, height) [px], ``fps``, ``n_frames`` and the point tables
        (``control``, ``measurement``, ``fixed``: :class:`~trussnb.io.case.PointsTable`).

    Raises
    ------
    trussnb.io.video.VideoError
        The video cannot be read.
    CaseError
        A file missing, a column missing or not numeric, a repeated label, fewer than
        6 control or 3 measurement points, control points on one plane, a point
        outside the frame, or a label given differently in the two files (each
        names the file and the points).
    """
    from trussnb.io.video import VideoReader

    with VideoReader(video) as v:
        size, fps, n_frames = (v.width, v.height), v.fps, v.n_frames
    if structure is not None and not hasattr(structure, "xyz"):
        from trussnb.model.structure_file import StructureError, read_structure

        try:
            structure = read_structure(structure)
        except StructureError as exc:
            raise CaseError(str(exc)) from None
    c = _with_nodes(control_points, read_points(control_points), structure)
    m = _with_nodes(measurement_points, read_points(measurement_points), structure)
    for path, t, minimum, what in ((control_points, c, MIN_CONTROL_POINTS, "control"),
                                   (measurement_points, m, MIN_MEASUREMENT_POINTS,
                                    "measurement")):
        if len(t) < minimum:
            raise CaseError(f"{path}: {len(t)} {what} points; at least {minimum} are needed"
                            + (" (Eq. 2: the DLT's 11 unknowns)" if what == "control" else
                               " (modal identification)"))
        _finite(path, t.labels, t.uv, "u, v")
        _finite(path, t.labels, t.xyz, "X, Y, Z")
        _in_frame(path, t.labels, t.uv, size)
    spread = np.linalg.svd(c.xyz - c.xyz.mean(0), compute_uv=False)
    if spread[-1] < _COPLANAR_RATIO * spread[0]:
        raise CaseError(f"{control_points}: the control points lie on one plane (their "
                        f"smallest spread is {spread[-1]:.3g} m against {spread[0]:.3g} m); "
                        f"the DLT (Eq. 2) needs points on two depth levels")
    both = set(c.labels) & set(m.labels)
    for lab in sorted(both):
        i, j = c.labels.index(lab), m.labels.index(lab)
        if not (np.allclose(c.uv[i], m.uv[j]) and np.allclose(c.xyz[i], m.xyz[j])):
            raise CaseError(f"point {lab!r} is in {control_points} and {measurement_points} "
                            f"with different pixels or coordinates ({c.uv[i]}, {c.xyz[i]} "
                            f"against {m.uv[j]}, {m.xyz[j]}); a point is clicked once")
    pts = {**dict(zip(m.labels, map(tuple, m.xyz))), **dict(zip(c.labels, map(tuple, c.xyz)))}
    seen: dict[tuple, str] = {}
    for lab, xyz in pts.items():
        key = tuple(np.round(xyz, 6))
        if key in seen:
            raise CaseError(f"{seen[key]!r} and {lab!r} are the same point {xyz} under two "
                            f"labels (in {control_points} / {measurement_points}); give a "
                            f"point one label in both files")
        seen[key] = lab
    f = None
    if fixed_points is not None:
        f = read_points(fixed_points)
        _finite(fixed_points, f.labels, f.uv, "u, v")
        _in_frame(fixed_points, f.labels, f.uv, size)
        clash = sorted(set(f.labels) & (set(c.labels) | set(m.labels)))
        if clash:
            raise CaseError(f"{fixed_points}: static points may not be control or "
                            f"measurement points: {', '.join(clash)}")
    if rois is not None:
        from trussnb.io.case import point_rois

        if not Path(rois).is_file():
            raise CaseError(f"ROI file not found: {rois}")
        for lab, (u0, v0, u1, v1) in point_rois(rois, m.labels, m.uv).items():
            if u0 < 0 or v0 < 0 or u1 > size[0] or v1 > size[1]:
                raise CaseError(f"{rois}: the ROI of {lab} is partly outside the "
                                f"{size[0]}×{size[1]} frame")
    ref = (None if reference_sensors is None
           else read_reference_sensors(reference_sensors, m.labels))
    if ref is not None and n_frames and fps:
        span = ref.time[-1] - ref.time[0]
        if span < 0.5 * n_frames / fps:
            raise CaseError(f"{reference_sensors}: the sensors' record spans {span:.3g} s, "
                            f"less than half the video's {n_frames / fps:.3g} s")
    return {"size": size, "fps": fps, "n_frames": n_frames, "control": c, "measurement": m,
            "fixed": f, "structure": structure, "reference": ref}


def _case_yaml(name: str, readout_s: float, fps: float, baseline: str = "") -> str:
    import json

    return (f"# A user case (issue 17), made by 'python -m trussnb new-case'. Any key of\n"
            f"# params/defaults.yaml may be set here; the world's defaults: params/worlds/user.yaml.\n"
            f"case:\n  name: {json.dumps(name)}\n"
            f"  baseline: {json.dumps(baseline)}   # the first visit this one is compared with\n"
            f"world:\n  name: user\n"
            f"video:\n  fps: {fps:.6g}        # the video's nominal rate, as its file says\n"
            f"compensation:\n  readout_s: {readout_s:.6g}   # the camera's rolling-shutter readout [s]; 0: global shutter\n")


def new_case(name: str, video, control_points, measurement_points, *, fixed_points=None,
             lens_target=None, structure=None, reference_sensors=None, rois=None,
             baseline: str = "", readout_s: float = 0.0, force: bool = False) -> Path:
    """Make user case ``name``'s input folder from the user's files (module docstring).

    Everything is checked first (:func:`check_user_inputs`); nothing is written if a
    check fails.

    Parameters
    ----------
    name : str
        The case's name (letters, digits, '_' and '-'; not a Table 1 case's).
    video, control_points, measurement_points : path
        The video and the two point files.
    fixed_points : path, optional
        Static scene points.
    lens_target : path, optional
        A checkerboard video filmed with the same camera (lens calibration).
    structure : path, optional
        The structure file (``structure.yaml``): points may name its nodes, and
        stage 05 pairs each found mode with the structure's FE modes.
    reference_sensors : path, optional
        Contact sensors' records, the reference of Eq. 10
        (:func:`read_reference_sensors`).
    rois : path, optional
        ROI rectangles, one per measurement point at most
        (:func:`trussnb.io.case.point_rois`).
    baseline : str, optional
        The user case of the structure's first visit, whose geometry optimum and
        twin this one reuses ("": none); it must exist and measure the same
        points.
    readout_s : float, optional
        The camera's rolling-shutter readout time [s] (0: global shutter).
    force : bool, optional
        Replace an existing case of the same name.

    Returns
    -------
    Path
        The input folder.

    Raises
    ------
    CaseError
        As :func:`check_user_inputs`, a bad name, a case that exists (without
        ``force``), a lens target that is missing, or a negative readout.
    """
    _check_name(name)
    if not readout_s >= 0:
        raise CaseError(f"readout_s must be >= 0 s, got {readout_s}")
    if lens_target is not None and not Path(lens_target).is_file():
        raise CaseError(f"lens target video not found: {lens_target}")
    info = check_user_inputs(video, control_points, measurement_points, fixed_points, structure,
                             reference_sensors, rois)
    if baseline:
        _check_baseline(name, baseline, info)
    out = user_input_dir(name)
    if out.exists() and not force:
        raise CaseError(f"user case {name!r} exists ({out}); use --force to replace it")
    tmp = out.with_name(f".{name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    shutil.copy2(video, tmp / f"{VIDEO_STEM}{Path(video).suffix.lower()}")
    shutil.copy2(control_points, tmp / USER_FILES["control_points"])
    shutil.copy2(measurement_points, tmp / USER_FILES["measurement_points"])
    if fixed_points is not None:
        shutil.copy2(fixed_points, tmp / USER_FILES["fixed_points"])
    if lens_target is not None:
        shutil.copy2(lens_target, tmp / f"lens_target{Path(lens_target).suffix.lower()}")
    if structure is not None:
        shutil.copy2(structure, tmp / USER_FILES["structure"])
    if reference_sensors is not None:
        shutil.copy2(reference_sensors, tmp / USER_FILES["reference_sensors"])
    if rois is not None:
        shutil.copy2(rois, tmp / USER_FILES["rois"])
    (tmp / USER_FILES["params"]).write_text(_case_yaml(name, readout_s, info["fps"], baseline))
    old = out.with_name(f".{name}.old")
    shutil.rmtree(old, ignore_errors=True)
    if out.exists():
        out.rename(old)                    # the old case is kept until the new one is in place
    tmp.rename(out)                        # all or nothing
    shutil.rmtree(old, ignore_errors=True)
    return out


def _check_baseline(name: str, baseline: str, info: dict) -> None:
    """A later visit's baseline: an existing user case, not itself, with the same points."""
    if baseline == name:
        raise CaseError(f"case {name!r} cannot be its own baseline")
    src = user_input_dir(baseline)
    if not (src / USER_FILES["params"]).exists():
        raise CaseError(f"baseline {baseline!r} is not a user case (no {src / USER_FILES['params']}); "
                        f"make the first visit's case first")
    theirs = read_points(src / USER_FILES["measurement_points"]).labels
    if sorted(theirs) != sorted(info["measurement"].labels):
        raise CaseError(f"baseline {baseline!r} measures points {sorted(theirs)}, this visit "
                        f"{sorted(info['measurement'].labels)}: a later visit measures the "
                        f"same points (its modes are compared point by point)")


def _write_reference(path: Path, ref: ReferenceSensors, node: dict, case: str) -> None:
    """``reference_displacement.nc`` in the contact-sensor form of the field world (the
    sensors' own clock ``sensor_time``; a node and a direction per sensor)."""
    import xarray as xr

    from trussnb.io import conventions as cv

    ds = xr.Dataset(
        {"displacement": (("sensor_time", "sensor"), ref.displacement,
                          cv.attrs("m", "contact sensor displacement (the user's record)"))},
        coords={"sensor_time": ("sensor_time", ref.time, cv.attrs("s", "the sensors' clock")),
                "sensor": ("sensor", [f"{lab}:{d}" for lab, d in zip(ref.labels,
                                                                     ref.directions)],
                           cv.attrs("1", "sensor (point:direction)")),
                "node": ("sensor", [node[lab] for lab in ref.labels],
                         cv.attrs("1", "node number of the point it is on")),
                "direction": ("sensor", list(ref.directions),
                              cv.attrs("1", "measured direction"))},
        attrs={"case": case, "kind": "user",
               "note": "the user's contact sensors (the reference of Eq. 10), on their own "
                       "clock"})
    cv.write_dataset(ds, path)


def _write_points(path: Path, labels, uv, xyz, nodes) -> None:
    lines = ["label,u,v,X,Y,Z,node"]
    for lab, (u, v), (x, y, z), n in zip(labels, uv, xyz, nodes):
        lines.append(f"{lab},{u:.4f},{v:.4f},{x:.6f},{y:.6f},{z:.6f},{int(n)}")
    path.write_text("\n".join(lines) + "\n")


def import_case(params, folder) -> dict[str, Path]:
    """Stage 00 of a user case: its inputs checked again and put in the pipeline's form.

    The measurement points become ``sensor_points.csv`` and the control points that
    are not measurement points ``picked_points.csv``, numbered as nodes 1 … n
    (measurement points first); the video is linked (or copied), and the static
    points and the lens target are copied. Nothing is rendered; no truth is written.

    Parameters
    ----------
    params : trussnb.io.params.Params
        A user case's (world ``user``).
    folder : path
        The results folder (``<outputs>/user/<profile>/<case>``).

    Returns
    -------
    dict
        Dataset key → path of what was written.
    """
    import json
    import os

    src = user_input_dir(params.case)
    vids = sorted(src.glob(f"{VIDEO_STEM}.*"))
    if not vids:
        raise CaseError(f"{src}: the user case has no video")
    fixed = src / USER_FILES["fixed_points"]
    struct = src / USER_FILES["structure"]
    sensors = src / USER_FILES["reference_sensors"]
    rois = src / USER_FILES["rois"]
    info = check_user_inputs(vids[0], src / USER_FILES["control_points"],
                             src / USER_FILES["measurement_points"],
                             fixed if fixed.exists() else None,
                             struct if struct.exists() else None,
                             sensors if sensors.exists() else None,
                             rois if rois.exists() else None)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob(f"{VIDEO_STEM}.*"):
        old.unlink()
    video = out / vids[0].name
    try:
        os.link(vids[0], video)
    except OSError:
        shutil.copy2(vids[0], video)
    for key, present in (("fixed_points", fixed.exists()), ("lens_target", bool(sorted(src.glob("lens_target.*")))),
                         ("structure", struct.exists()), ("rois", rois.exists()),
                         ("reference_displacement", sensors.exists())):
        stale = out / (USER_FILES[key] if key in USER_FILES else FILES[key])
        if not present and stale.exists():
            stale.unlink()          # an earlier version of the case had it; this one has not
    m, c = info["measurement"], info["control"]
    if info["structure"] is not None:     # the structure's node numbers (stage 05 pairs modes)
        node: dict[str, int] = {}
        for t in (c, m):               # a node given in either file wins over none
            for lab, k in zip(t.labels, t.nodes if t.nodes is not None else [-1] * len(t)):
                if int(k) > 0 or lab not in node:
                    node[lab] = int(k)
        free = iter(range(len(info["structure"].xyz) + 1, 10 ** 6))
        node = {lab: (k if k > 0 else next(free)) for lab, k in node.items()}
        shutil.copy2(struct, out / USER_FILES["structure"])
    else:
        node = {lab: k + 1 for k, lab in enumerate(m.labels)}
        extra = [k for k, lab in enumerate(c.labels) if lab not in node]
        for k in extra:
            node[c.labels[k]] = len(node) + 1
    files = {"video": video}
    _write_points(out / FILES["sensor_points"], m.labels, m.uv, m.xyz,
                  [node[x] for x in m.labels])
    _write_points(out / FILES["picked_points"], c.labels, c.uv, c.xyz,
                  [node[x] for x in c.labels])
    files.update(sensor_points=out / FILES["sensor_points"],
                 picked_points=out / FILES["picked_points"])
    if info["fixed"] is not None:
        shutil.copy2(fixed, out / FILES["fixed_points"])
        files["fixed_points"] = out / FILES["fixed_points"]
    if rois.exists():
        shutil.copy2(rois, out / FILES["rois"])
        files["rois"] = out / FILES["rois"]
    if info["reference"] is not None:
        _write_reference(out / FILES["reference_displacement"], info["reference"], node,
                         params.case)
        files["reference_displacement"] = out / FILES["reference_displacement"]
    lens = sorted(src.glob("lens_target.*"))
    if lens:
        shutil.copy2(lens[0], out / FILES["lens_target"])
        files["lens_target"] = out / FILES["lens_target"]
    manifest = {"user_case": params.case, "inputs": str(src), "frames": info["n_frames"],
                "fps": info["fps"], "size": list(info["size"]),
                "files": {k: p.name for k, p in files.items()},
                "settings": json.loads(params.to_json())}
    (out / FILES["manifest"]).write_text(json.dumps(manifest, indent=1))
    files["manifest"] = out / FILES["manifest"]
    return files

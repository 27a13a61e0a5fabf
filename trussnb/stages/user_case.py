"""A user's own case: their video and points, no truth anywhere.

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

Records without a case: ``python -m trussnb identify RECORDS.csv [--fs F]
[--bands lo:hi ...]`` (:func:`identify_records`) finds the modes of records a
user already has (``time,<channel>,…`` or ``<channel>,…``, see
:func:`read_records`) and writes them as stage 05 does for a case
(``modes.csv``, ``modes.uff``, ``modes.nc``).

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
    Static scene points (for the camera-motion compensation).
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

from trussnb.io.case import (FILES, USER_FILES, VIDEO_STEM, CaseError, read_csv_text,
                             read_points, separator_hint)
from trussnb.stages.export import MODES_CSV, MODES_UFF

__all__ = ["USER_FILES", "MIN_CONTROL_POINTS", "MIN_MEASUREMENT_POINTS", "check_user_inputs",
           "new_case", "import_case", "user_input_dir", "read_reference_sensors",
           "ReferenceSensors", "Records", "read_records", "records_of_tracking",
           "identify_records", "RECORD_OUTPUTS"]

#: Eq. 2: 11 unknowns of the DLT, two equations per point; 6 points, not coplanar.
MIN_CONTROL_POINTS = 6
#: A mode shape needs a few points; FDD needs at least 3 channels to tell modes apart.
MIN_MEASUREMENT_POINTS = 3
_COPLANAR_RATIO = 1e-3          # smallest / largest spread of the control points


def user_input_dir(name: str) -> Path:
    """The input folder of user case ``name``.

    Parameters
    ----------
    name : str
        The case's name.

    Returns
    -------
    Path
        ``<outputs>/user/cases/<name>`` (:func:`trussnb.io.params.user_cases_dir`).
    """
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


def _nums(values) -> str:
    """Numbers as plain text, "(1.1811, 0, 2.5)" (never numpy reprs)."""
    return "(" + ", ".join(f"{float(x):g}" for x in np.ravel(values)) + ")"


def _in_frame(path, labels, uv, size) -> None:
    w, h = size
    bad = [lab for lab, (u, v) in zip(labels, uv) if not (0 <= u <= w - 1 and 0 <= v <= h - 1)]
    if bad:
        raise CaseError(f"{path}: points outside the {w}×{h} frame: {', '.join(bad)}")


def _finite(path, labels, arr, columns) -> None:
    """Refuse a value that is not a finite number (NaN, inf), naming each point and column.

    Parameters
    ----------
    path : path
        The file, named in the message.
    labels : sequence of str
        The points (rows).
    arr : ndarray, shape (n, len(columns))
        Their values.
    columns : str
        The columns' names, comma-separated (``"u, v"``, ``"X, Y, Z"``).

    Raises
    ------
    CaseError
        ``"<path>: not a finite number (NaN or inf) in column X for S3; in columns
        Y, Z for S5"``.
    """
    names = [c.strip() for c in columns.split(",")]
    bad = []
    for lab, row in zip(labels, np.asarray(arr, float)):
        cols = [c for c, x in zip(names, row) if not np.isfinite(x)]
        if cols:
            bad.append(f"in column{'s' if len(cols) > 1 else ''} {', '.join(cols)} for {lab}")
    if bad:
        raise CaseError(f"{path}: not a finite number (NaN or inf) {'; '.join(bad)}")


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
        # given besides the node, X, Y, Z are compared with it: a NaN would pass unseen
        _finite(path, table.labels, table.xyz, "X, Y, Z")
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

    Parameters
    ----------
    path : path
        The CSV.
    measurement_labels : iterable of str
        The case's measurement points (each sensor must be on one).

    Returns
    -------
    ReferenceSensors
        The clock [s], each sensor's point and direction, and the records [m].

    Raises
    ------
    CaseError
        No ``time`` column, a column not named ``<label>:<x|y|z>``, a label that is
        not a measurement point, a sensor given twice, a time axis that does not
        increase, a value that is not finite, or fewer than 10 samples (each named).
    """
    import csv
    import io

    path = Path(path)
    if not path.is_file():
        raise CaseError(f"reference sensors file not found: {path}")
    rows = [r for r in csv.reader(io.StringIO(read_csv_text(path), newline=""))
            if r and any(c.strip() for c in r)]
    if not rows:
        raise CaseError(f"{path}: empty")
    head = [c.strip() for c in rows[0]]
    if not head or head[0] != "time":
        raise CaseError(f"{path}: the first column must be 'time' [s], got {head[:1]}"
                        + separator_hint(head))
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


@dataclass(frozen=True)
class Records:
    """Records as read from a CSV by :func:`read_records`.

    Parameters
    ----------
    path : Path
        The file.
    channels : list of str
        The channels' names (the header, without ``time``).
    data : ndarray, shape (n, n_channels)
        The samples, finite.
    time : ndarray, shape (n,) or None
        The ``time`` column [s], if the file has one.
    """

    path: Path
    channels: list
    data: np.ndarray
    time: np.ndarray | None


def read_records(path) -> Records:
    """Read a records CSV: a header of channel names, then one row per sample.

    A column named ``time`` [s] (anywhere) is the samples' instants; every other
    column is a channel. A UTF-8 byte-order mark is ignored.

    Parameters
    ----------
    path : path
        The CSV file (comma-separated, '.' decimals).

    Returns
    -------
    Records

    Raises
    ------
    CaseError
        The file is missing, empty, not UTF-8, ';'- or tab-separated (a hint says
        so), has an empty or repeated column name, no channel, a row with the
        wrong number of values, a value that is not a number (column, row and
        value named) or one that is NaN or infinite (column and rows named).
    """
    import csv
    import io

    path = Path(path)
    if not path.is_file():
        raise CaseError(f"records file not found: {path}")
    reader = csv.reader(io.StringIO(read_csv_text(path), newline=""))
    rows, lines = [], []
    for r in reader:
        if r and any(c.strip() for c in r):
            rows.append([c.strip() for c in r])
            lines.append(reader.line_num)
    if not rows:
        raise CaseError(f"{path}: empty (a header of channel names, then one row per sample)")
    head = rows[0]
    hint = separator_hint(head)
    if hint and len(head) == 1:
        raise CaseError(f"{path}: one column only{hint}")
    if any(not h for h in head):
        raise CaseError(f"{path}: the header has an empty column name (column "
                        f"{head.index('') + 1}); name every column")
    dup = sorted({h for h in head if head.count(h) > 1})
    if dup:
        raise CaseError(f"{path}: column names must be unique; repeated: {', '.join(dup)}")
    channels = [h for h in head if h != "time"]
    if not channels:
        raise CaseError(f"{path}: no channel column (only 'time')")
    body, body_lines = rows[1:], lines[1:]
    for r, line in zip(body, body_lines):
        if len(r) != len(head):
            raise CaseError(f"{path}: line {line} has {len(r)} values, the header "
                            f"{len(head)}" + separator_hint(r))
    cols = {}
    for j, name in enumerate(head):
        vals = np.empty(len(body))
        for k, (r, line) in enumerate(zip(body, body_lines)):
            try:
                vals[k] = float(r[j])
            except ValueError:
                raise CaseError(f"{path}: column {name!r} is not numeric: line {line} holds "
                                f"{r[j]!r}" + ("; decimals are written with '.'"
                                               if "," in r[j] else "")) from None
        bad = np.flatnonzero(~np.isfinite(vals))
        if len(bad):
            where = ", ".join(str(body_lines[k]) for k in bad[:5]) + (" …" if len(bad) > 5
                                                                       else "")
            raise CaseError(f"{path}: column {name!r} has {len(bad)} NaN or infinite "
                            f"value(s), at line(s) {where}: every sample must be a number "
                            f"(fill or cut the gap)")
        cols[name] = vals
    data = (np.column_stack([cols[c] for c in channels]) if body
            else np.zeros((0, len(channels))))
    return Records(path, channels, data, cols.get("time"))


def records_of_tracking(path, *, min_share: float = 0.9) -> Records:
    """A tracking's pixel displacements as records (the ``track`` command's netCDF).

    Each point's axes its ROI determines (``determined``; an edge determines one)
    become channels ``<point>_u`` / ``<point>_v`` [px]; a channel measured in fewer
    than ``min_share`` of the frames is left out (a warning names it); the frames a
    channel misses (skipped blank or repeated frames, lost frames) are filled by
    linear interpolation in time, with a warning that counts them.

    Parameters
    ----------
    path : path
        A tracking written by :func:`trussnb.stages.track.track_points_file`
        (``python -m trussnb track``).
    min_share : float, optional
        Least share of measured frames of a channel kept [1].

    Returns
    -------
    Records
        Channels [px] and the frames' ``time`` [s].

    Raises
    ------
    CaseError
        The file is missing or is not a tracking, or no channel is measured often
        enough.

    Warns
    -----
    UserWarning
        Channels left out; samples filled in.
    """
    import warnings

    from trussnb.io import conventions as cv

    path = Path(path)
    if not path.is_file():
        raise CaseError(f"records file not found: {path}")
    ds = cv.open_dataset(path)
    if "displacement_px" not in ds:
        raise CaseError(f"{path}: not a tracking (no displacement_px); give the netCDF the "
                        f"track command wrote, or a records CSV")
    d = ds.displacement_px.values                                # (time, point, axis)
    det = (ds.determined.values.astype(bool) if "determined" in ds
           else np.ones(d.shape[1:], bool))
    t = ds.time.values.astype(float)
    channels, cols, dropped, filled = [], [], [], 0
    for k, p in enumerate(ds.point.values):
        for j, a in enumerate(("u", "v")):
            if not det[k, j]:
                continue
            y = d[:, k, j]
            ok = np.isfinite(y)
            if ok.mean() < min_share or ok.sum() < 2:
                dropped.append(f"{p}_{a} ({100 * ok.mean():.0f} %)")
                continue
            if not ok.all():
                filled += int((~ok).sum())
                y = np.interp(t, t[ok], y[ok])
            channels.append(f"{p}_{a}")
            cols.append(y)
    if dropped:
        warnings.warn(f"{path}: channels measured in fewer than {100 * min_share:.0f} % of the "
                      f"frames are left out: {', '.join(dropped)}", stacklevel=2)
    if not channels:
        raise CaseError(f"{path}: no point is measured in {100 * min_share:.0f} % of the "
                        f"frames; nothing to identify")
    if filled:
        warnings.warn(f"{path}: {filled} samples of {len(channels)} channels were not "
                      f"measured (skipped or lost frames) and are filled by linear "
                      f"interpolation", stacklevel=2)
    return Records(path, channels, np.column_stack(cols), t - t[0])


#: The files :func:`identify_records` writes into its folder (the first two by
#: :func:`trussnb.stages.export.export_modes`, as for a user case).
RECORD_OUTPUTS = {"csv": MODES_CSV, "uff": MODES_UFF, "nc": "modes.nc"}


def _records_rate(rec: Records, fs: float | None) -> float:
    """The sampling rate: ``fs``, or the ``time`` column's (which must be uniform, and
    agree with ``fs`` within 1 % when both are given)."""
    if rec.time is None:
        if fs is None:
            raise CaseError(f"{rec.path}: no sampling rate: give it (fs, --fs F [Hz]) or add "
                            f"a 'time' column [s]")
        return float(fs)
    t = rec.time
    if len(t) < 2:
        raise CaseError(f"{rec.path}: {len(t)} sample(s): the time column gives no rate")
    dt_k = np.diff(t)
    if not np.all(dt_k > 0):
        k = int(np.flatnonzero(dt_k <= 0)[0])
        raise CaseError(f"{rec.path}: time does not increase at sample {k + 2} "
                        f"({float(t[k]):g} s then {float(t[k + 1]):g} s)")
    dt = float(t[-1] - t[0]) / (len(t) - 1)
    off = np.abs(t - (t[0] + dt * np.arange(len(t)))) / dt
    if off.max() > 0.1:      # rounding of printed times passes; a dropped sample does not
        k = int(np.argmax(off))
        raise CaseError(f"{rec.path}: the time column is not uniformly spaced: sample "
                        f"{k + 1} ({float(t[k]):g} s) is {float(off[k]):.2f} steps off the "
                        f"uniform clock of {dt:g} s (a gap or a dropped sample?); FDD needs "
                        f"uniform samples: resample the records first")
    if fs is not None and abs(float(fs) * dt - 1) > 0.01:
        raise CaseError(f"{rec.path}: fs {float(fs):g} Hz, but the time column's spacing "
                        f"{dt:g} s gives {1 / dt:g} Hz; give one or make them agree")
    return float(fs) if fs is not None else 1.0 / dt


def identify_records(path, fs: float | None = None, bands=None, *, out=None,
                     nperseg: int | None = None, write: bool = True,
                     method: str | None = None):
    """The modes of records in a CSV: :func:`~trussnb.method.modal_id.identify_modes`,
    written as stage 05 writes a user case's.

    Every input is checked, and the modes found, before anything is written.

    Parameters
    ----------
    path : path
        The records: a CSV (:func:`read_records`) or the netCDF of a tracking
        (``.nc``, :func:`records_of_tracking`: each point's measured axes [px]); taken
        as displacements [m] where a unit is written (the UFF's records, the spectrum's label) — the frequencies,
        damping ratios and unit-norm shapes do not depend on it.
    fs : float, optional
        Sampling rate [Hz]; default: from the ``time`` column (uniform).
    bands : sequence of (lo, hi), optional
        [Hz] one mode per band; default: every mode the records show (at least 2
        channels).
    out : path, optional
        The folder written (created): :data:`RECORD_OUTPUTS`; default
        ``<stem>_modes`` beside the CSV.
    nperseg : int, optional
        Welch segment length [samples] (resolution fs / nperseg); default the
        schema's ``modal.nperseg``. A record shorter than it is analysed in one
        segment of the whole record, with a warning
        (:func:`~trussnb.method.modal_id.segment_length`).
    write : bool, optional
        Write the files (False: only return the dataset).
    method : {"robust", "classic", "ssi"}, optional
        The estimator (default the schema's ``modal.method``): "ssi" finds the modes
        as SSI-cov's clusters of stable poles, each with its FDD/EFDD cross-check.

    Returns
    -------
    modal : xarray.Dataset
        As stage 05's ``modal_id`` of a user case (one record, ``whole``):
        ``frequency_fdd``, ``frequency_efdd`` [Hz], ``damping_efdd``,
        ``singular_index``, ``shape`` (record, mode, point) with the channels as
        points, and the singular values (frequency, singular); with ``method="ssi"``
        also ``frequency_ssi`` [Hz], ``damping_ssi`` and ``mpc_ssi``. Attribute
        ``method``.
    files : dict
        ``{"csv", "uff", "nc"}`` → path written (empty without ``write``).

    Raises
    ------
    CaseError
        As :func:`read_records`; no rate, a non-uniform or contradicting time
        column.
    trussnb.method.modal_basics.ModalIDError
        From :func:`~trussnb.method.modal_id.identify_modes` (a bad band, one
        channel without bands, a record of fewer than
        :data:`~trussnb.method.modal_id.MIN_SEGMENT` samples, …), or no mode found.
    """
    import xarray as xr

    from trussnb.io import conventions as cv
    from trussnb.method.modal_basics import ModalIDError
    from trussnb.io.params import schema_defaults
    from trussnb.method.modal_id import identify_modes, segment_length, svd_spectrum
    from trussnb.stages.export import export_modes

    rec = records_of_tracking(path) if Path(path).suffix == ".nc" else read_records(path)
    rate = _records_rate(rec, fs)
    n, n_ch = rec.data.shape
    if nperseg is None:
        nperseg = schema_defaults("modal")["nperseg"]
    if method is None:
        method = schema_defaults("modal")["method"]
    try:
        nperseg = segment_length(n, nperseg, fs=rate)
    except ModalIDError as exc:
        raise ModalIDError(f"{rec.path}: {exc}") from None
    y = rec.data
    modes = identify_modes(y, rate, bands, nperseg=nperseg, method=method)
    if not modes:
        raise ModalIDError(f"{rec.path}: no mode found (the singular values have no peak of "
                           f"a coherent shape); a longer record or more channels may show one"
                           + ("" if bands is None else ", or other bands"))
    f, S, _, _ = svd_spectrum(y, rate, nperseg=nperseg)
    n_sv = min(3, S.shape[1])
    dims = ("record", "mode")
    time = rec.time if rec.time is not None else np.arange(n) / rate
    modal = xr.Dataset(
        {"frequency_fdd": (dims, [[m.frequency_fdd for m in modes]],
                           cv.attrs("Hz", "FDD peak frequency")),
         "frequency_efdd": (dims, [[m.frequency_efdd for m in modes]],
                            cv.attrs("Hz", "EFDD natural frequency")),
         "damping_efdd": (dims, [[m.damping_efdd for m in modes]],
                          cv.attrs("1", "EFDD damping ratio")),
         "singular_index": (dims, [[m.singular_index for m in modes]],
                            cv.attrs("1", "singular vector picked (0: the first)")),
         "shape": (("record", "mode", "point"), [[np.real(m.shape) for m in modes]],
                   cv.attrs("1", "mode shape at the channels (unit norm)")),
         "singular_values": (("frequency", "singular"), S[:, :n_sv],
                             cv.attrs("m2/Hz", "singular values of the CSD matrix")),
         **({"frequency_ssi": (dims, [[m.frequency_ssi for m in modes]],
                               cv.attrs("Hz", "SSI-cov natural frequency")),
             "damping_ssi": (dims, [[m.damping_ssi for m in modes]],
                             cv.attrs("1", "SSI-cov damping ratio")),
             "mpc_ssi": (dims, [[m.mpc_ssi for m in modes]],
                         cv.attrs("1", "modal phase collinearity of the SSI shape"))}
            if method == "ssi" else {})},
        coords={"record": ("record", ["whole"], cv.attrs("1", "samples analysed")),
                "n_samples": ("record", [n], cv.attrs("1", "samples in the record")),
                "mode": ("mode", np.arange(1, len(modes) + 1),
                         cv.attrs("1", "mode (in band order)" if bands is not None
                                  else "mode found (ascending frequency)")),
                "point": ("point", list(rec.channels), cv.attrs("1", "channel")),
                "frequency": ("frequency", f, cv.attrs("Hz", "frequency line")),
                "singular": ("singular", np.arange(1, n_sv + 1),
                             cv.attrs("1", "singular value number"))},
        attrs={"records": str(rec.path), "fs": rate, "nperseg": nperseg,
               "bands": "" if bands is None else ";".join(f"{float(a):g}:{float(b):g}"
                                                          for a, b in bands),
               "conversion": "records", "method": method})
    if not write:
        return modal, {}
    folder = Path(out) if out is not None else rec.path.with_name(f"{rec.path.stem}_modes")
    folder.mkdir(parents=True, exist_ok=True)
    # the records as the UFF's time histories (dataset 58), in stage 04's form
    disp = xr.Dataset(
        {"displacement": (("conversion", "time", "point", "component"),
                          y[None, :, :, None], cv.attrs("m", "the records"))},
        coords={"conversion": ("conversion", ["records"], cv.attrs("1", "source")),
                "time": ("time", time, cv.attrs("s", "time")),
                "point": ("point", list(rec.channels), cv.attrs("1", "channel")),
                "component": ("component", ["z"], cv.attrs("1", "component"))})
    files = export_modes(modal, disp, folder)
    files["nc"] = cv.write_dataset(modal, folder / RECORD_OUTPUTS["nc"],
                                   settings={"records": str(rec.path), "fs": rate,
                                             "nperseg": nperseg,
                                             "bands": [] if bands is None else
                                             [[float(a), float(b)] for a, b in bands]})
    return modal, files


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
    reference_sensors : path, optional
        Contact sensors' records (:func:`read_reference_sensors`), spanning at
        least half the video.
    rois : path, optional
        The measurement points' own ROI rectangles, inside the frame.

    Returns
    -------
    dict
        ``size`` (width, height) [px], ``fps``, ``n_frames``, the point tables
        (``control``, ``measurement``, ``fixed``: :class:`~trussnb.io.case.PointsTable`),
        ``structure`` (the StructureFile or None) and ``reference``
        (:class:`ReferenceSensors` or None).

    Raises
    ------
    trussnb.io.video.VideoError
        The video cannot be read, or it decodes fewer frames than its container
        declares (a truncated file; :func:`trussnb.io.video.check_decodes`).
    CaseError
        A file missing, a column missing or not numeric, a value that is not finite
        (NaN: named with its column, also where a node column gives the
        coordinates), a repeated label, fewer than
        6 control or 3 measurement points, control points on one plane, a point
        outside the frame, or a label given differently in the two files (each
        names the file and the points).
    """
    from trussnb.io.video import VideoReader, check_decodes

    with VideoReader(video) as v:
        size, fps, n_frames = (v.width, v.height), v.fps, v.n_frames
    check_decodes(video)     # a truncated file still declares every frame: decode to the end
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
                            f"with different pixels or coordinates ({_nums(c.uv[i])}, "
                            f"{_nums(c.xyz[i])} against {_nums(m.uv[j])}, {_nums(m.xyz[j])}); "
                            f"a point is clicked once")
    pts = {**dict(zip(m.labels, map(tuple, m.xyz))), **dict(zip(c.labels, map(tuple, c.xyz)))}
    seen: dict[tuple, str] = {}
    for lab, xyz in pts.items():
        key = tuple(np.round(xyz, 6))
        if key in seen:
            raise CaseError(f"{seen[key]!r} and {lab!r} are the same point {_nums(xyz)} under two "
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

    return (f"# A user case, made by 'python -m trussnb new-case'. Any key of\n"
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
    trussnb.io.video.VideoError
        The video or the lens target cannot be read, or is truncated (fewer
        frames decode than its container declares).
    """
    _check_name(name)
    if not readout_s >= 0:
        raise CaseError(f"readout_s must be >= 0 s, got {readout_s}")
    if lens_target is not None and not Path(lens_target).is_file():
        raise CaseError(f"lens target video not found: {lens_target}")
    if lens_target is not None:
        from trussnb.io.video import check_decodes

        check_decodes(lens_target)          # opens, and is not truncated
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


def import_case(params, folder, *, force: bool = False, jobs: int = 1,
                progress: bool = True) -> dict[str, Path]:
    """Stage 00 of a user case: its inputs checked again and put in the pipeline's form.

    ``force``, ``jobs`` and ``progress`` are those of the synthetic worlds' stage 00
    (:func:`trussnb.synth.pbgm.ensure_case`), accepted so that the stage table calls
    both alike (:func:`trussnb.stages.table.run_stage`); a user's inputs are always
    checked and imported again, and nothing is rendered.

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
    force, jobs, progress
        Accepted and not used (see above).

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

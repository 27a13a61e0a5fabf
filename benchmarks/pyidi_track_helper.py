"""Helper that pyidi's own virtual environment runs (it never imports trussnb).

    /tmp/pyidi_venv/bin/python benchmarks/pyidi_track_helper.py JOB.json

``JOB.json`` holds ``video`` (path), ``points_rc`` (n x 2 integer (row, col),
pyidi's order), ``repeats`` (timed calls; one untimed warm-up call comes
first, which is when numba loads or compiles its kernel; no repeats where that
call took more than ``max_repeat_s``, default 30 s) and ``runs``: a list
of ``{"name", "method": "LK" | "SOF", "config": {...}}``, the keyword arguments
of ``LucasKanade.configure`` / ``SimplifiedOpticalFlow.configure``.
``out_dir`` receives, for every run, ``<name>.npy``: the displacement
(time, point, (u, v)) [px] of the last call (u the column, v the row, as
trussnb orders them; NaN where pyidi lost a point), and ``result.json``: the
pyidi version, every call's wall time [s] (reader + method + points +
``get_displacements``), the points pyidi reported lost (``failed_points``) and
the warnings it raised.

Used by ``benchmarks/bench_real_recordings.py`` and ``benchmarks/bench_startup.py``.
"""
from __future__ import annotations

import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np


def _one_call(pyidi, video_path: str, points_rc: np.ndarray, method: str, config: dict):
    video = pyidi.VideoReader(video_path)
    if method == "LK":
        m = pyidi.LucasKanade(video)
    elif method == "SOF":
        m = pyidi.SimplifiedOpticalFlow(video)
    else:
        raise ValueError(f"unknown method {method!r}")
    m.set_points(points_rc)
    m.configure(**config)
    d = np.asarray(m.get_displacements(autosave=False), dtype=float)   # (point, time, (row, col))
    failed = {int(k): {kk: int(vv) for kk, vv in v.items()}
              for k, v in getattr(m, "failed_points", {}).items()}
    n = video.N
    return d, failed, n


def main(job_file: str) -> None:
    job = json.loads(Path(job_file).read_text())
    import pyidi

    out = Path(job["out_dir"])
    out.mkdir(parents=True, exist_ok=True)
    pts = np.asarray(job["points_rc"], dtype=int)
    result = {"pyidi_version": pyidi.__version__, "video": job["video"], "runs": {}}
    for run in job["runs"]:
        times, caught = [], []
        d = failed = None
        for k in range(1 + int(job.get("repeats", 3))):
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                t0 = time.perf_counter()
                d, failed, n = _one_call(pyidi, job["video"], pts, run["method"], run["config"])
                times.append(time.perf_counter() - t0)
            if k == 0:
                caught = sorted({f"{x.category.__name__}: {str(x.message)[:300]}" for x in w})
                if times[0] > float(job.get("max_repeat_s", 30)):
                    break         # not cheap: the one call is the measurement
        disp = np.transpose(d, (1, 0, 2))[:, :, ::-1]          # (time, point, (u, v))
        np.save(out / f"{run['name']}.npy", disp)
        result["runs"][run["name"]] = {
            "method": run["method"], "config": run["config"], "n_frames_video": int(n),
            "warmup_s": times[0], "times_s": times[1:],
            "median_s": float(np.median(times[1:])) if len(times) > 1 else times[0],
            "failed_points": failed, "warnings": caught,
        }
    (out / "result.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])

"""Benchmark: trussnb's tracker with its defaults against pyidi's Lucas–Kanade on real recordings.

    .venv/bin/python benchmarks/bench_real_recordings.py [--repeats 3] [--only beam,tacoma]
        [--pyidi-python /tmp/pyidi_venv/bin/python] [--json PATH]

What is measured
----------------
Four real, public camera recordings, full length (copied out of the bare git
mirrors of ladisk/pyidi and ladisk/pyMRAW into ``/tmp/real_recordings/``):

* ``beam``: Photron ``beam.cihx/.mraw`` (pyMRAW ``data/``), 1024 x 80, 12-bit,
  4 frames at 20 fps, a speckled beam;
* ``showcase``: Photron ``data_showcase.cih/.mraw`` (pyidi ``data/``), 640 x 40,
  8-bit, 75 frames at 150 fps, two bright bars (pyidi's ``Showcase.ipynb``);
* ``cine``: Phantom ``data_small_cine.cine`` (pyidi ``data/``), 256 x 32, 10-bit
  packed (12-bit linear), 235 frames at 100 fps;
* ``tacoma``: ``tacoma_bridge.mp4`` (pyidi ``data/``), 334 x 250 H.264 at 30 fps,
  the historic film of the Tacoma Narrows bridge filmed from its deck.

On each, the same points (below, chosen on frame 0 as pyidi's own examples
choose them) are tracked by

(a) **trussnb with its defaults**: ``trussnb.stages.track.track_points_file``
    with ``settings=None`` (the schema's ``tracking.*`` scaled to the video's
    width) and ``allow_lost=True``, in this process;
(b) **pyidi's** ``LucasKanade`` with its documented settings (the defaults of
    ``LucasKanade.configure``: ``pad=2, max_nfev=20, tol=1e-8, int_order=3,
    reference_image=0``, one process, numba kernel), run in pyidi's own virtual
    environment as a subprocess (``benchmarks/pyidi_track_helper.py``), twice:
    ``LK-doc`` with pyidi's ROI (``roi_size`` default (9, 9); on the Tacoma film
    the 37 x 37 of pyidi's own example on that file,
    ``examples/Showcase_PyIDI_videoreader.ipynb``) and ``LK-sameROI`` with the
    ROI trussnb's defaults give that width (so both look at the same patch);
(c) on ``showcase`` also pyidi's ``SimplifiedOpticalFlow`` with the settings of
    pyidi's ``Showcase.ipynb`` on that file (``subset_size=3,
    reference_range=(0, 10)``); SOF measures along the image gradient only, and
    its output is taken relative to its frame 0.

Reported per recording and method: the points kept (a finite displacement in
at least 95 % of the frames after frame 0, both axes; and on at least one
axis: trussnb leaves the undetermined axis of an edge ROI NaN), each point's
valid-frame fraction, and the wall time of one call (reader, tracker and, for
trussnb, writing the netCDF; median of ``--repeats`` calls after an untimed
first call, whose time is reported as well: for pyidi that is when numba loads
its cached kernel, or compiles it, ~15 s, the first time a frame type is seen on
this machine; a method whose first call took more than 30 s is not repeated:
pyidi's MP4 reader decodes from the file's start for every frame, so the film
takes minutes. Interpreter start and imports are not included, see
``benchmarks/bench_startup.py``). Per pair (trussnb against each pyidi run, and
pyidi's two ROIs against each other as a yardstick of what the ROI alone
changes): the RMS difference per axis [px] over the frames after frame 0 that
both measured, pooled over the points, and the median over points of the
per-point Pearson correlation, next to the motion's size (median over points
of the std of the pair's second method). The u axis of points on straight
horizontal edges (``edge_only``; u is not determined there) is left out of the
pooled numbers. There is no ground truth on these recordings: the pyidi runs
are the reference trussnb is compared against.

The numbers go to ``outputs/benchmarks/real_recordings.json`` (or ``--json``),
the displacements (``.npy``, time x point x (u, v)) to ``/tmp/rr_bench/<recording>/``
(or ``--work``). Without pyidi's environment (``/tmp/pyidi_venv``, made by
``python3 -m venv /tmp/pyidi_venv && /tmp/pyidi_venv/bin/pip install pyidi``; or
``--pyidi-python`` / ``$PYIDI_PYTHON``, or ``.venv-bench``) only trussnb's side
runs, the report says so at the top and the bottom, and the exit code is 2.
``--reuse-pyidi`` takes a pyidi run from ``--work`` whose job (video, points,
settings) is unchanged. Another trussnb tree (e.g. ``git archive HEAD`` unpacked
in /tmp) is measured with ``PYTHONPATH=/that/tree``; the JSON records which
trussnb ran.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RECORDINGS_DIR = Path("/tmp/real_recordings")
WORK = Path("/tmp/rr_bench")
HELPER = Path(__file__).resolve().parent / "pyidi_track_helper.py"
MIRRORS = {"pyidi": Path("/work/.mirror/ladisk+pyidi/repo"),
           "pyMRAW": Path("/work/.mirror/ladisk+pyMRAW/repo")}
KEEP = 0.95       # a point is kept with a finite displacement in >= 95 % of the frames

# Points are (label, u column, v row) [px of frame 0], integers (pyidi's LK centres
# its ROI on an integer pixel). Each was placed by looking at frame 0 rendered to PNG.
RECORDINGS = {
    "beam": {
        "mirror": "pyMRAW", "files": ["data/beam.cihx", "data/beam.mraw"], "open": "beam.cihx",
        # A row of points along the speckled beam's mid-line (the beam fills rows
        # ~29-58 and columns ~10-1000), every 100 px as pyidi's Showcase_MS_mag
        # places a row of points along its speckled beam: speckle is texture in both
        # directions, and a 23 px ROI at row 43 stays on the beam (rows 32-54). The
        # columns miss the suspension wires (u ~ 27, 45, 977, 993) and the lamp
        # above the beam (u ~ 160, rows 10-25).
        "points": [(f"B{k}", 100 * k, 43) for k in range(1, 10)],
    },
    "showcase": {
        "mirror": "pyidi", "files": ["data/data_showcase.cih", "data/data_showcase.mraw"],
        "open": "data_showcase.cih",
        # pyidi's Showcase.ipynb's own four points on this file (row, col) = (26, 20),
        # (18, 180), (26, 340), (26, 500): the upper edge of the lower bar (row ~25)
        # and the lower edge of the upper bar (row ~17), where the gradient is high;
        # plus four more on the lower bar's upper edge to make a row every 80 px.
        # Only S1 (u = 20) has the bar's end (u ~ 13) in its ROI: the others are
        # straight horizontal edges, which determine v only.
        "points": [("S1", 20, 26), ("S2", 180, 18), ("S3", 340, 26), ("S4", 500, 26),
                   ("S5", 100, 26), ("S6", 260, 26), ("S7", 420, 26), ("S8", 580, 26)],
        "edge_only": ["S2", "S3", "S4", "S5", "S6", "S7", "S8"],
        "sof": {"subset_size": 3, "reference_range": [0, 10]},
    },
    "cine": {
        "mirror": "pyidi", "files": ["data/data_small_cine.cine"], "open": "data_small_cine.cine",
        # Horizontal stripes with a dark round head (u ~ 138-164, v ~ 1-28) and a dark
        # block at the bottom (u ~ 97-124, v >= 26). 2-D texture: the head's left and
        # right rim where the stripes end against it (C1, C2), its lower rim (C3), the
        # block's two top corners (C4, C5); and two points on the plain stripes (C6,
        # C7), edge-only like pyidi's showcase points. Rows stay <= 25 (the frame has
        # 32): at row 26 pyidi's 9 x 9 ROI plus its 1 px pad touches the last row, it
        # warns "Reached image edge" and returns 1 px jumps in v (seen in a trial run).
        "points": [("C1", 138, 14), ("C2", 164, 14), ("C3", 151, 25), ("C4", 98, 25),
                   ("C5", 124, 25), ("C6", 40, 13), ("C7", 210, 13)],
        "edge_only": ["C6", "C7"],
    },
    "tacoma": {
        "mirror": "pyidi", "files": ["data/tacoma_bridge.mp4"], "open": "tacoma_bridge.mp4",
        # The picture fills rows ~13-235 (black letterbox bars above and below).
        # On the deck and what stands on it: T1 = pyidi's own example point on this
        # film, (row, col) = (130, 100), where the left railing meets the curb; T2 the
        # bright sign on a left railing post; T3 the car on the far deck (dark body,
        # bright trim, against road and sky); T4 where a vertical cable meets the top
        # of the right railing against the sky; T5 the far end of the centre line at
        # the tower's foot. All are >= 20 px inside the picture so pyidi's 37 x 37 ROI
        # fits in frame 0.
        "points": [("T1", 100, 130), ("T2", 43, 100), ("T3", 175, 110), ("T4", 294, 80),
                   ("T5", 203, 118)],
        "lk_doc_roi": 37,     # pyidi examples/Showcase_PyIDI_videoreader.ipynb, this file
    },
}
LK_DOC = {"pad": 2, "max_nfev": 20, "tol": 1e-8, "int_order": 3, "reference_image": 0,
          "processes": 1, "verbose": 0, "show_pbar": False}      # LucasKanade.configure defaults
LK_DEFAULT_ROI = 9                                              # LucasKanade.configure default


def _fetch(name: str) -> Path:
    """The recording's full files under /tmp/real_recordings (copied from its mirror)."""
    rec = RECORDINGS[name]
    RECORDINGS_DIR.mkdir(parents=True, exist_ok=True)
    for f in rec["files"]:
        dest = RECORDINGS_DIR / Path(f).name
        if dest.exists() and dest.stat().st_size > 0:
            continue
        git = MIRRORS[rec["mirror"]]
        if not git.exists():
            raise SystemExit(f"{name}: {dest} is missing and so is the mirror {git}")
        blob = subprocess.run(["git", f"--git-dir={git}", "show", f"HEAD:{f}"],
                              check=True, capture_output=True).stdout
        dest.write_bytes(blob)
    return RECORDINGS_DIR / rec["open"]


def _find_pyidi(arg: str | None) -> tuple[str | None, str]:
    cands = [arg, os.environ.get("PYIDI_PYTHON"), "/tmp/pyidi_venv/bin/python",
             str(ROOT / ".venv-bench/bin/python")]
    tried = []
    for c in cands:
        if not c:
            continue
        tried.append(c)
        if not Path(c).exists():
            continue
        r = subprocess.run([c, "-c", "import pyidi; print(pyidi.__version__)"],
                           capture_output=True, text=True)
        if r.returncode == 0:
            return c, r.stdout.strip()
    return None, "not found (tried: " + ", ".join(tried) + ")"


def _valid(d: np.ndarray, skipped=None) -> dict:
    """Per point: share of the frames after frame 0 with a finite value (both axes,
    u, v, any axis), over the frames a tracker did not skip as carrying no new image
    (``skipped``: trussnb's blank and repeated frames, e.g. the film's hold copies)."""
    f = np.isfinite(d[1:])
    if skipped is not None:
        f = f[~np.asarray(skipped, bool)[1:]]
    return {"both": f.all(-1).mean(0), "u": f[..., 0].mean(0), "v": f[..., 1].mean(0),
            "any": f.any(-1).mean(0)}


def _summary(d: np.ndarray, labels: list[str], skipped=None) -> dict:
    v = _valid(d, skipped)
    return {"valid_both": dict(zip(labels, v["both"].round(4).tolist())),
            "valid_u": dict(zip(labels, v["u"].round(4).tolist())),
            "valid_v": dict(zip(labels, v["v"].round(4).tolist())),
            "kept_2d": [lab for lab, x in zip(labels, v["both"]) if x >= KEEP],
            "kept_1axis": [lab for lab, u, w in zip(labels, v["u"], v["v"])
                           if max(u, w) >= KEEP]}


def _compare(a: np.ndarray, b: np.ndarray, labels: list[str], edge_only=()) -> dict:
    """RMS difference per axis over frames after 0 both measured (pooled over points),
    per-point Pearson r, and the motion's size in b. The u axis of an ``edge_only``
    point (a straight horizontal edge: u is not determined by its texture) is left
    out of the pooled numbers (still in ``per_point``)."""
    t = min(len(a), len(b))          # a container may decode a frame more in one reader
    a, b = a[:t], b[:t]
    out = {"per_point": {}, "n_frames_compared": t}
    sq, n = np.zeros(2), np.zeros(2, int)
    rs = [[], []]
    for j, lab in enumerate(labels):
        pp = {}
        for ax, name in enumerate("uv"):
            x, y = a[1:, j, ax], b[1:, j, ax]
            ok = np.isfinite(x) & np.isfinite(y)
            k = int(ok.sum())
            pp[f"n_{name}"] = k
            if k == 0:
                pp[f"rms_{name}"] = pp[f"r_{name}"] = None
                continue
            e = x[ok] - y[ok]
            pooled = not (name == "u" and lab in edge_only)
            if pooled:
                sq[ax] += float(np.sum(e ** 2))
                n[ax] += k
            pp[f"rms_{name}"] = float(np.sqrt(np.mean(e ** 2)))
            r = None
            if k >= 3 and np.std(x[ok]) > 1e-9 and np.std(y[ok]) > 1e-9:
                r = float(np.corrcoef(x[ok], y[ok])[0, 1])
                if pooled:
                    rs[ax].append(r)
            pp[f"r_{name}"] = r
            pp[f"std_b_{name}"] = float(np.std(y[ok]))
        out["per_point"][lab] = pp
    for ax, name in enumerate("uv"):
        out[f"n_{name}"] = int(n[ax])
        out[f"rms_{name}"] = float(np.sqrt(sq[ax] / n[ax])) if n[ax] else None
        out[f"r_{name}"] = float(np.median(rs[ax])) if rs[ax] else None
        out[f"n_points_r_{name}"] = len(rs[ax])
        stds = [np.nanstd(b[1:, j, ax]) for j in range(len(labels))
                if np.isfinite(b[1:, j, ax]).sum() > 1
                and not (name == "u" and labels[j] in edge_only)]
        out[f"motion_std_{name}"] = float(np.median(stds)) if stds else None
    return out


def _run_trussnb(video: Path, points_csv: Path, out_nc: Path, repeats: int) -> dict:
    from trussnb.stages.track import track_points_file
    times, caught = [], []
    ds = None
    for k in range(1 + repeats):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            t0 = time.perf_counter()
            ds = track_points_file(video, points_csv, out_nc, progress=False, allow_lost=True)
            times.append(time.perf_counter() - t0)
        if k == 0:
            caught = sorted({f"{x.category.__name__}: {str(x.message)[:300]}" for x in w})
            if times[0] > 30:         # not cheap: one call only
                break
    s = json.loads(ds.attrs["tracking_settings"])
    return {"disp": ds.displacement_px.transpose("time", "point", "axis").values.astype(float),
            "first_s": times[0], "times_s": times[1:],
            "median_s": float(np.median(times[1:] if len(times) > 1 else times)),
            "settings": s, "warnings": caught,
            "frames_skipped_repeated": int(ds.attrs.get("frames_skipped_repeated", 0)),
            "frames_skipped_blank": int(ds.attrs.get("frames_skipped_blank", 0)),
            "n_frames": int(ds.sizes["time"]), "fps": float(ds.attrs["fps"]),
            "skipped": (ds.frame_status.values != "") if "frame_status" in ds else None}


def _run_pyidi(py: str, video: Path, pts: list, runs: list, out_dir: Path, repeats: int,
               reuse: bool = False) -> dict:
    job = {"video": str(video), "points_rc": [[v, u] for _, u, v in pts], "repeats": repeats,
           "out_dir": str(out_dir), "runs": runs}
    out_dir.mkdir(parents=True, exist_ok=True)
    jf = out_dir / "job.json"
    done = out_dir / "result.json"
    same = (reuse and jf.exists() and done.exists()
            and json.loads(jf.read_text()) == json.loads(json.dumps(job)))
    if not same:
        done.unlink(missing_ok=True)
        jf.write_text(json.dumps(job, indent=1))
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        r = subprocess.run([py, str(HELPER), str(jf)], capture_output=True, text=True,
                           timeout=3600, cwd=str(out_dir), env=env)
        if r.returncode != 0:
            raise RuntimeError(f"pyidi helper failed on {video.name}:\n{r.stderr[-3000:]}")
    res = json.loads(done.read_text())
    res["reused"] = bool(same)
    for name, info in res["runs"].items():
        info["disp"] = np.load(out_dir / f"{name}.npy")
    return res


def _fmt(x, nd=3):
    return "-" if x is None else f"{x:.{nd}f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed calls per method (median)")
    ap.add_argument("--only", default="", help="comma-separated recordings (default all)")
    ap.add_argument("--pyidi-python", default=None, help="python of pyidi's environment")
    ap.add_argument("--json", default=None, help="where to write the numbers")
    ap.add_argument("--work", default=str(WORK), help="folder for points, tracks, pyidi runs")
    ap.add_argument("--reuse-pyidi", action="store_true",
                    help="reuse a pyidi run whose job (video, points, settings) is unchanged "
                         "(its numbers do not depend on trussnb's)")
    ap.add_argument("--label", default="", help="a name for this run, kept in the JSON")
    a = ap.parse_args()
    work_root = Path(a.work)
    names = [n for n in (a.only.split(",") if a.only else RECORDINGS)]
    py, pyidi_version = _find_pyidi(a.pyidi_python)
    if py is None:
        print("!" * 78)
        print(f"pyidi's environment is MISSING: {pyidi_version}.\n"
              "Make it with:  python3 -m venv /tmp/pyidi_venv && "
              "/tmp/pyidi_venv/bin/pip install pyidi\n"
              "(or point --pyidi-python / $PYIDI_PYTHON at one). Only trussnb runs now; "
              "there is no comparison.")
        print("!" * 78)
    import trussnb
    from trussnb.io.paths import outputs_dir
    tpath = Path(trussnb.__file__).resolve().parents[1]
    git = subprocess.run(["git", "-C", str(tpath), "rev-parse", "HEAD"], capture_output=True,
                         text=True).stdout.strip() or "not a git work tree"
    dirty = subprocess.run(["git", "-C", str(tpath), "status", "--porcelain", "trussnb"],
                           capture_output=True, text=True).stdout.splitlines()
    report = {"created": time.strftime("%Y-%m-%d %H:%M:%S"), "trussnb_path": str(tpath),
              "trussnb_git": git, "trussnb_dirty_files": dirty, "label": a.label,
              "trussnb_version": getattr(trussnb, "__version__", None),
              "pyidi_python": py, "pyidi_version": pyidi_version if py else None,
              "cpu_count": os.cpu_count(), "loadavg_start": os.getloadavg(),
              "keep_threshold": KEEP, "recordings": {}}
    for name in names:
        rec = RECORDINGS[name]
        video = _fetch(name)
        work = work_root / name
        work.mkdir(parents=True, exist_ok=True)
        pcsv = work / "points.csv"
        with open(pcsv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["label", "u", "v"])
            w.writerows(rec["points"])
        labels = [p[0] for p in rec["points"]]
        print(f"[{name}] trussnb ...", flush=True)
        tr = _run_trussnb(video, pcsv, work / "trussnb.nc", a.repeats)
        np.save(work / "trussnb.npy", tr["disp"])
        roi_t = int(tr["settings"]["roi_size"])
        methods = {"trussnb": {**{k: v for k, v in tr.items() if k not in ("disp", "skipped")},
                               "roi": roi_t, **_summary(tr["disp"], labels, tr["skipped"])}}
        disps = {"trussnb": tr["disp"]}
        if py is not None:
            roi_d = int(rec.get("lk_doc_roi", LK_DEFAULT_ROI))
            runs = [{"name": "LK-doc", "method": "LK",
                     "config": {**LK_DOC, "roi_size": [roi_d, roi_d]}},
                    {"name": "LK-sameROI", "method": "LK",
                     "config": {**LK_DOC, "roi_size": [roi_t, roi_t]}}]
            if "sof" in rec:
                runs.append({"name": "SOF", "method": "SOF",
                             "config": {**rec["sof"], "progress_bar": False}})
            print(f"[{name}] pyidi ...", flush=True)
            res = _run_pyidi(py, video, rec["points"], runs, work / "pyidi", a.repeats,
                             reuse=a.reuse_pyidi)
            for rn, info in res["runs"].items():
                d = info.pop("disp")
                if info["method"] == "SOF":
                    d = d - d[:1]          # SOF is relative to its averaged reference
                disps[rn] = d
                roi = info["config"].get("roi_size", [info["config"].get("subset_size")])[0]
                methods[rn] = {**info, "roi": roi, "first_s": info["warmup_s"],
                               "reused": res.get("reused", False),
                               **_summary(d, labels)}
        n_frames = tr["n_frames"]
        pairs = [("trussnb", "LK-doc"), ("trussnb", "LK-sameROI"), ("LK-sameROI", "LK-doc"),
                 ("trussnb", "SOF")]
        comps = {f"{x} vs {y}": _compare(disps[x], disps[y], labels, rec.get("edge_only", ()))
                 for x, y in pairs if x in disps and y in disps}
        report["recordings"][name] = {"video": str(video), "n_frames": n_frames,
                                      "fps": tr["fps"], "points": rec["points"],
                                      "edge_only": rec.get("edge_only", []),
                                      "methods": methods, "comparisons": comps}
    report["loadavg_end"] = os.getloadavg()
    out = Path(a.json) if a.json else outputs_dir() / "benchmarks" / "real_recordings.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1, default=float))

    print()
    print(f"trussnb from {tpath} (git {git[:10] if len(git) == 40 else git}, "
          f"{len(dirty)} uncommitted files under "
          f"trussnb/){' [' + a.label + ']' if a.label else ''}, pyidi "
          f"{report['pyidi_version'] or 'MISSING'}; kept = finite in >= {KEEP:.0%} of the "
          f"frames after frame 0; times: median of {a.repeats} calls (first call)")
    hdr = (f"{'recording':10} {'method':11} {'ROI':>4} {'kept 2D':>8} {'kept 1ax':>8} "
           f"{'time [s]':>16}  valid fraction (both axes) per point")
    print(hdr)
    print("-" * len(hdr))
    for name, r in report["recordings"].items():
        for m, info in r["methods"].items():
            n = len(r["points"])
            vf = " ".join(f"{lab}:{v:.2f}" for lab, v in info["valid_both"].items())
            print(f"{name:10} {m:11} {str(info['roi']):>4} {len(info['kept_2d']):>3}/{n:<4}"
                  f" {len(info['kept_1axis']):>3}/{n:<4} {info['median_s']:7.3f} "
                  f"({info['first_s']:6.2f})  {vf}")
    print()
    hdr = (f"{'recording':10} {'pair':24} {'n u/v':>11} {'RMS u':>7} {'RMS v':>7} "
           f"{'r u':>6} {'r v':>6} {'motion std u/v':>15}")
    print(hdr)
    print("-" * len(hdr))
    for name, r in report["recordings"].items():
        for pair, c in r["comparisons"].items():
            print(f"{name:10} {pair:24} {c['n_u']:>5}/{c['n_v']:<5} {_fmt(c['rms_u']):>7} "
                  f"{_fmt(c['rms_v']):>7} {_fmt(c['r_u'], 2):>6} {_fmt(c['r_v'], 2):>6} "
                  f"{_fmt(c['motion_std_u'], 2):>7}/{_fmt(c['motion_std_v'], 2):<7}")
    print("n: samples (point x frame after frame 0) both measured; RMS [px] pooled over them; "
          "r: median over points of Pearson's r;\nmotion std: median over points of the "
          "second method's std [px]; the u axis of edge-only points (straight horizontal "
          "edges: " + ", ".join(l for r in report["recordings"].values()
                                for l in r["edge_only"]) + ") is left out.")
    load = max(report["loadavg_start"][0], report["loadavg_end"][0])
    if load > (os.cpu_count() or 1) * 0.75:
        print(f"!! load average up to {load:.1f} on {os.cpu_count()} cores: other work was "
              f"running, the times are inflated")
    print(f"\nnumbers: {out}")
    if py is None:
        print("pyidi's environment is MISSING: no comparison was made (see the top).")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

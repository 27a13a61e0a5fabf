"""Benchmark: wall time of ``python -m trussnb track`` from a shell, against pyidi's, and its imports.

    .venv/bin/python benchmarks/bench_startup.py [--repeats 5] [--pyidi-python PATH] [--json PATH]

What is measured
----------------
The full 75-frame ``data_showcase.cih/.mraw`` (640 x 40, 8-bit, 150 fps; from
the ladisk/pyidi mirror, copied to ``/tmp/real_recordings/``), with the eight
points of ``benchmarks/bench_real_recordings.py`` (pyidi's ``Showcase.ipynb``
points and four more on the same edge). Every command is a new interpreter
started as a shell would start it (``subprocess``, one at a time), so each run
pays interpreter start, imports, reading and tracking: the wall time a user
waits. "Cold" means a new process; the OS file cache and the ``__pycache__`` /
numba caches are warm (one untimed run of each command first). Median of
``--repeats`` (5) runs each:

* ``python -c pass`` and ``python -c "import trussnb"`` (baselines, trussnb's venv);
* ``python -m trussnb track VIDEO POINTS --out OUT.nc --allow-lost --quiet``
  (the defaults; ``--allow-lost`` because the defaults lose the straight-edge
  points of this recording and would stop otherwise). Target: <= 2 s;
* pyidi (its own venv): ``python -c pass``, ``python -c "import pyidi"``, and a
  script doing what pyidi's Showcase does on this file: ``VideoReader``,
  ``SimplifiedOpticalFlow`` (``subset_size=3, reference_range=(0, 10)``),
  ``get_displacements``, ``numpy.save``; the same with ``LucasKanade`` (its
  documented defaults, 9 x 9 ROI).

Printed: the table, the ratio of trussnb's ``track`` to pyidi's SOF and LK
runs, and the 10 slowest imports of the ``track`` command
(``python -X importtime -m trussnb track ...``, median of 3 runs per module):
by cumulative time among the third-party top-level packages (with the place in
trussnb where each is first imported, found by a second run with an import hook:
what to make lazy) and by self time. The
numbers go to ``outputs/benchmarks/startup.json`` (or ``--json``). Another
trussnb tree is measured with ``PYTHONPATH=/that/tree`` (pyidi's commands run
without it); without pyidi's environment only trussnb's rows run (exit code 2).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_real_recordings import RECORDINGS, ROOT, _fetch, _find_pyidi  # noqa: E402

WORK = Path("/tmp/rr_bench/startup")
PY = str(ROOT / ".venv/bin/python")
TARGET_S = 2.0

PYIDI_SCRIPT = """
import sys, numpy as np, pyidi
video = pyidi.VideoReader(sys.argv[1])
if sys.argv[2] == "SOF":
    m = pyidi.SimplifiedOpticalFlow(video)
    m.set_points(np.array({pts}))
    m.configure(subset_size=3, reference_range=(0, 10), progress_bar=False)
else:
    m = pyidi.LucasKanade(video)
    m.set_points(np.array({pts}))
    m.configure(roi_size=(9, 9), verbose=0, show_pbar=False)
np.save(sys.argv[3], m.get_displacements(autosave=False))
"""


def _time(cmd: list[str], repeats: int, env=None) -> dict:
    """Wall times of ``cmd`` (a new process each time): one untimed run, then ``repeats``."""
    def once():
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=str(WORK), env=env)
        dt = time.perf_counter() - t0
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
        return dt
    warm = once()
    ts = [once() for _ in range(repeats)]
    return {"cmd": cmd, "warmup_s": warm, "times_s": ts, "median_s": statistics.median(ts)}


_LINE = re.compile(r"^import time:\s+(\d+)\s+\|\s+(\d+)\s+\|(\s*)(\S+)\s*$")


def _importtime(cmd: list[str]) -> list[dict]:
    """Parse ``-X importtime`` of one run: module, self [s], cumulative [s], the trussnb
    module that imported it (nearest trussnb ancestor)."""
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=str(WORK))
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    rows = []
    for line in r.stderr.splitlines():
        m = _LINE.match(line)
        if m:
            rows.append({"module": m.group(4), "self_s": int(m.group(1)) / 1e6,
                         "cum_s": int(m.group(2)) / 1e6, "level": len(m.group(3)) // 2})
    # children are printed before their parent, one level deeper: a parent claims
    # every pending row of a deeper level
    pending: list[int] = []
    parent = [None] * len(rows)
    for i, row in enumerate(rows):
        keep = []
        for j in pending:
            if rows[j]["level"] > row["level"]:
                parent[j] = i
            else:
                keep.append(j)
        pending = keep + [i]
    for i, row in enumerate(rows):
        row["parent"] = None if parent[i] is None else rows[parent[i]]["module"]
        p, by = parent[i], None
        while p is not None:
            if rows[p]["module"].startswith("trussnb"):
                by = rows[p]["module"]
                break
            p = parent[p]
        row["imported_by"] = by
    return rows


WHO_SCRIPT = r"""
import json, runpy, sys, traceback
seen = {}
class Finder:
    def find_spec(self, name, path=None, target=None):
        top = name.partition(".")[0]
        if top in seen or top.startswith(("trussnb", "_")) or top in sys.stdlib_module_names:
            return None
        raw = traceback.extract_stack()[:-1]
        if any(f.filename == "<frozen importlib.util>" and f.name == "find_spec"
               for f in raw[-4:]):
            return None           # importlib.util.find_spec: a look, not an import
        st = [f for f in raw
              if not f.filename.startswith("<frozen") and "importlib" not in f.filename]
        idx = [i for i, f in enumerate(st) if "/trussnb/" in f.filename]
        if idx:
            i = idx[-1]
            via = next((f for f in st[i + 1:] if "/trussnb/" not in f.filename), None)
            seen[top] = {"trussnb": f"{st[i].filename.split('/trussnb/')[-1]}:{st[i].lineno} "
                                    f"{st[i].name}",
                         "via": None if via is None else
                         f"{via.filename.split('site-packages/')[-1]}:{via.lineno}"}
        else:
            seen[top] = {"trussnb": None, "via": "interpreter start (site / .pth)"}
        return None
sys.meta_path.insert(0, Finder())
out = sys.argv[1]
sys.argv = ["trussnb"] + sys.argv[2:]
try:
    runpy.run_module("trussnb", run_name="__main__", alter_sys=True)
except SystemExit:
    pass
json.dump(seen, open(out, "w"), indent=1)
"""


def _who_imports(track: list[str]) -> dict:
    """For each third-party top-level package the ``track`` command imports: the
    innermost trussnb frame on the stack at its first import, and the first
    non-trussnb frame after it (a package imported at run time, e.g. by xarray's
    ``to_netcdf``, shows the call that triggered it)."""
    script = WORK / "who_imports.py"
    script.write_text(WHO_SCRIPT)
    out = WORK / "who_imports.json"
    r = subprocess.run([track[0], str(script), str(out)] + track[3:], capture_output=True,
                       text=True, cwd=str(WORK))
    if r.returncode != 0 or not out.exists():
        return {}
    return json.loads(out.read_text())


def _slowest(runs: list[list[dict]], n: int = 10) -> tuple[list[dict], list[dict]]:
    """Median over runs; third-party packages by cumulative time (a package's time is
    the sum of the cumulative times of its outermost modules: ``scipy.ndimage``
    imported by trussnb counts for scipy; what a package imports of other packages
    counts for it too), and all modules by self time."""
    agg: dict[str, dict] = {}
    pkg: dict[str, list[float]] = {}
    for rows in runs:
        tot: dict[str, float] = {}
        for row in rows:
            top = row["module"].partition(".")[0]
            if row["parent"] is None or row["parent"].partition(".")[0] != top:
                tot[top] = tot.get(top, 0.0) + row["cum_s"]
        for k, v in tot.items():
            pkg.setdefault(k, []).append(v)
        for row in rows:
            a = agg.setdefault(row["module"], {"module": row["module"], "self": [], "cum": [],
                                               "level": row["level"],
                                               "imported_by": row["imported_by"]})
            a["self"].append(row["self_s"])
            a["cum"].append(row["cum_s"])
    med = [{"module": a["module"], "self_s": statistics.median(a["self"]),
            "cum_s": statistics.median(a["cum"]), "level": a["level"],
            "imported_by": a["imported_by"]} for a in agg.values()]
    third = [{"module": k, "cum_s": statistics.median(v + [0.0] * (len(runs) - len(v)))}
             for k, v in pkg.items()
             if not k.startswith(("trussnb", "_")) and k not in sys.stdlib_module_names]
    by_cum = sorted(third, key=lambda m: -m["cum_s"])[:n]
    by_self = sorted(med, key=lambda m: -m["self_s"])[:n]
    return by_cum, by_self


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--pyidi-python", default=None)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    WORK.mkdir(parents=True, exist_ok=True)
    video = _fetch("showcase")
    pts = RECORDINGS["showcase"]["points"]
    pcsv = WORK / "points.csv"
    pcsv.write_text("label,u,v\n" + "".join(f"{l},{u},{v}\n" for l, u, v in pts))
    track = [PY, "-m", "trussnb", "track", str(video), str(pcsv), "--out",
             str(WORK / "track.nc"), "--allow-lost", "--quiet"]
    py, pv = _find_pyidi(a.pyidi_python)
    if py is None:
        print(f"!!! pyidi's environment is MISSING: {pv}\n!!! make it with: python3 -m venv "
              f"/tmp/pyidi_venv && /tmp/pyidi_venv/bin/pip install pyidi; pyidi rows skipped")

    res = {"created": time.strftime("%Y-%m-%d %H:%M:%S"), "video": str(video),
           "n_points": len(pts), "repeats": a.repeats, "cpu_count": os.cpu_count(),
           "loadavg_start": os.getloadavg(), "pyidi_version": pv if py else None,
           "trussnb_path": subprocess.run([PY, "-c", "import trussnb; print(trussnb.__file__)"],
                                          capture_output=True, text=True, cwd="/tmp"
                                          ).stdout.strip(),
           "pythonpath": os.environ.get("PYTHONPATH", ""),
           "runs": {}}
    cmds = {"trussnb: python -c pass": [PY, "-c", "pass"],
            "trussnb: import trussnb": [PY, "-c", "import trussnb"],
            "trussnb: track (defaults)": track}
    if py is not None:
        script = WORK / "pyidi_showcase.py"
        script.write_text(PYIDI_SCRIPT.format(pts=[[v, u] for _, u, v in pts]))
        cmds.update({"pyidi: python -c pass": [py, "-c", "pass"],
                     "pyidi: import pyidi": [py, "-c", "import pyidi"],
                     "pyidi: SOF script": [py, str(script), str(video), "SOF",
                                           str(WORK / "sof.npy")],
                     "pyidi: LK script": [py, str(script), str(video), "LK",
                                          str(WORK / "lk.npy")]})
    no_pp = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for name, cmd in cmds.items():
        print(f"{name} ...", flush=True)
        res["runs"][name] = _time(cmd, a.repeats, env=no_pp if name.startswith("pyidi") else None)

    print("[importtime] ...", flush=True)
    it_runs = [_importtime([PY, "-X", "importtime"] + track[1:]) for _ in range(3)]
    by_cum, by_self = _slowest(it_runs)
    who = _who_imports(track)
    for m in by_cum:
        w = who.get(m["module"], {})
        m["first_imported_at"] = w.get("trussnb")
        m["via"] = w.get("via")
    total = statistics.median(sum(r["self_s"] for r in rows) for rows in it_runs)
    res.update(importtime_total_s=total, slowest_third_party=by_cum, slowest_self=by_self,
               loadavg_end=os.getloadavg())
    t = res["runs"]["trussnb: track (defaults)"]["median_s"]
    ratios = {}
    for k in ("pyidi: SOF script", "pyidi: LK script"):
        if k in res["runs"]:
            ratios[k] = t / res["runs"][k]["median_s"]
    res["ratios_track_over"] = ratios
    out = Path(a.json) if a.json else ROOT / "outputs" / "benchmarks" / "startup.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))

    print(f"\ntrussnb: {res['trussnb_path']}; pyidi {res['pyidi_version']}")
    print(f"{video.name}, 75 frames, {len(pts)} points; median of {a.repeats} new processes "
          f"(after one untimed), load average {res['loadavg_start'][0]:.2f} at the start")
    print(f"{'command':28} {'median [s]':>10} {'min':>7} {'max':>7}")
    for name, r in res["runs"].items():
        print(f"{name:28} {r['median_s']:10.3f} {min(r['times_s']):7.3f} {max(r['times_s']):7.3f}")
    load = max(res["loadavg_start"][0], res["loadavg_end"][0])
    if load > (os.cpu_count() or 1) * 0.75:
        print(f"!! load average up to {load:.1f} on {os.cpu_count()} cores: other work was "
              f"running, the times above are inflated")
    print(f"\ntrussnb track: {t:.2f} s, target <= {TARGET_S:.1f} s: "
          f"{'MET' if t <= TARGET_S else 'NOT MET'}")
    for k, v in ratios.items():
        print(f"ratio trussnb track / {k}: {v:.2f}")
    print(f"\nimports of `trussnb track` (-X importtime, median of 3): {total:.2f} s in all")
    print("10 slowest third-party packages (cumulative time; where trussnb first imports "
          "each: its innermost frame, then the first frame outside trussnb):")
    for m in by_cum:
        print(f"  {m['cum_s']:7.3f} s  {m['module']:14} <- {m['first_imported_at']}  "
              f"[via {m['via']}]")
    print("10 slowest single modules (self time; the trussnb module whose import statement "
          "pulls it in, '-' when imported at run time):")
    for m in by_self:
        print(f"  {m['self_s']:7.3f} s  {m['module']:44} <- {m['imported_by'] or '-'}")
    print(f"\nnumbers: {out}")
    return 0 if py is not None else 2


if __name__ == "__main__":
    sys.exit(main())

"""Compare two trussnb batch output folders to prove a refactor changed no result.

Run the batch before and after a refactor (``--run`` pins BLAS and numba to one
thread so the numbers are reproducible), then compare the two folders file by
file. Only results are compared: notebooks, logs, ``batch.json`` and
``batch_summary.json`` hold timings and paths that always differ; they are skipped.

Usage
-----
::

    python tools/compare_batches.py BEFORE_DIR AFTER_DIR [--rtol 1e-12] [--profile quick]
    python tools/compare_batches.py --run OUT_DIR [--profile quick] [--jobs 2]

``BEFORE_DIR``/``AFTER_DIR`` are output roots (what ``TRUSSNB_OUTPUTS`` points
at); cases are read from ``<root>/<profile>/<case>/`` (``<root>/<case>/`` for
the full profile). ``--run`` runs ``python -m trussnb batch --profile P --quiet
--jobs N`` with ``TRUSSNB_OUTPUTS=OUT_DIR`` and exits with its return code.

Rules
-----
* ``*.nc``: every data variable and coordinate needs the same dims and shape;
  numeric arrays pass if ``max|a-b| / max(max|a|, max|b|, tiny) <= rtol`` with
  identical NaN/NaT and inf positions; strings, objects and booleans must be
  equal. Dataset and variable attributes must be equal (numbers to ``rtol``),
  except those ending in ``_json`` (``settings_json``): their dotted keys added,
  removed or changed are reported as INFO, not failure (new parameters are
  expected). A changed dtype with equal values is INFO too.
* ``*.csv``: byte for byte; ``video.*``: sha256; other ``*.json``: parsed
  content, numbers to ``rtol``, ignoring keys containing ``time``, ``started``,
  ``finished`` or ``seconds``.
* A file on one side only is MISSING (before only) or NEW (after only).

The exit status is 0 when every file is identical to ``rtol``, 1 otherwise.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr

TINY = np.finfo(np.float64).tiny
SKIP_JSON = {"batch.json", "batch_summary.json"}
VOLATILE = ("time", "started", "finished", "seconds", "render_fps")  # clocks and speeds


def _flatten(obj, prefix=""):
    """Dotted path -> leaf value of nested dicts."""
    if not (isinstance(obj, dict) and obj):
        return {prefix: obj}
    return {kk: vv for k, v in obj.items()
            for kk, vv in _flatten(v, f"{prefix}.{k}" if prefix else str(k)).items()}


def _json_diff(a, b, rtol, path=""):
    """Dotted paths where two parsed JSON values differ (volatile keys ignored)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b), key=str):
            if any(w in str(k).lower() for w in VOLATILE):
                continue
            p = f"{path}.{k}" if path else str(k)
            if k not in a or k not in b:
                out.append(f"{p} only in {'after' if k not in a else 'before'}")
            else:
                out += _json_diff(a[k], b[k], rtol, p)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b))
                for d in _json_diff(x, y, rtol, f"{path}[{i}]")]
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (a, b)):
        close = a == b or abs(a - b) <= rtol * max(abs(a), abs(b), TINY)
        return [] if close else [f"{path}: {a!r} != {b!r}"]
    return [] if a == b else [f"{path}: {str(a)[:60]!r} != {str(b)[:60]!r}"]


def _array_diff(a, b):
    """Max relative difference of two same-shape arrays, or a string if not comparable."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind in "mM" and b.dtype.kind in "mM":
        na, nb = np.isnat(a), np.isnat(b)
        if not np.array_equal(na, nb):
            return "NaT positions differ"
        a, b = a[~na].astype("i8"), b[~nb].astype("i8")
    if a.dtype.kind not in "iufc" or b.dtype.kind not in "iufc":
        eq = (a == b) | ((a != a) & (b != b))  # object NaNs count as equal
        return 0.0 if np.all(eq) else f"{int(np.size(eq) - np.sum(eq))} value(s) differ"
    if np.array_equal(a, b):
        return 0.0
    dt = np.complex128 if "c" in a.dtype.kind + b.dtype.kind else np.float64
    a, b = a.astype(dt), b.astype(dt)
    na, nb = np.isnan(a), np.isnan(b)
    if not np.array_equal(na, nb):
        return f"NaN positions differ ({int(na.sum())} vs {int(nb.sum())} NaN)"
    fin = np.isfinite(a) & np.isfinite(b)
    if not np.array_equal(a[~fin & ~na], b[~fin & ~nb]):
        return "inf positions differ"
    a, b = a[fin], b[fin]
    if a.size == 0:
        return 0.0
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(a)), np.max(np.abs(b)), TINY))


#: The two output roots being compared: a path attribute (e.g. a tracking's
#: ``video``) is compared relative to its root.
ROOTS = ["", ""]


def _attrs_diff(name, aa, ba, rtol, diffs, infos, renamed=()):
    for k in sorted(set(aa) | set(ba)):
        label = f"{name}:{k}" if name else k
        if k.endswith("_json"):
            if aa.get(k) == ba.get(k):
                continue
            try:
                fa, fb = (_flatten(json.loads(x)) if x is not None else {}
                          for x in (aa.get(k), ba.get(k)))
            except (TypeError, ValueError):
                infos.append(f"INFO {label}: differs (not JSON)")
                continue
            parts = [f"{w} {ks}" for w, ks in (
                ("added", sorted(set(fb) - set(fa))), ("removed", sorted(set(fa) - set(fb))),
                ("changed", sorted(p for p in set(fa) & set(fb) if fa[p] != fb[p]))) if ks]
            infos.append(f"INFO {label} keys: " + "; ".join(parts or ["reordered only"]))
        elif k not in aa or k not in ba:
            diffs.append(f"attr {label} only in {'after' if k not in aa else 'before'}")
        else:
            a, b = aa[k], ba[k]
            if isinstance(a, str) and isinstance(b, str) and all(ROOTS):
                a, b = a.replace(ROOTS[0], "<root>"), b.replace(ROOTS[1], "<root>")
            d = _array_diff(a, b) if np.shape(a) == np.shape(b) else "shape"
            if isinstance(d, str) or d > rtol:
                line = f"attr differs {label}: {str(a)[:60]!r} != {str(b)[:60]!r}"
                (infos if name in renamed else diffs).append(
                    f"INFO {line} (renamed)" if name in renamed else line)


#: Dimension renames that gave each name one meaning (``component`` is always
#: the displacement's x, y, z; the error measure's x, z is ``error_component``),
#: applied to the *before* dataset, in order.
RENAMES = {"geometry_optimisation.nc": ({"component": "error_component"},
                                        {"component3": "component"}),
           "table3.nc": ({"component": "error_component"},)}


def compare_nc(pa, pb, rtol):
    """(differences, infos, summary) for two netCDF files."""
    diffs, infos, worst = [], [], 0.0
    with xr.open_dataset(pa, engine="h5netcdf") as da, xr.open_dataset(pb, engine="h5netcdf") as db:
        da.load(), db.load()
    renamed = set()
    for step in RENAMES.get(pa.name, ()):
        if all(k in da.variables and v not in da.variables for k, v in step.items()):
            da = da.rename(step)
            renamed |= set(step.values())
            infos.append(f"INFO before renamed {step}")
    _attrs_diff("", da.attrs, db.attrs, rtol, diffs, infos)
    names = sorted(set(da.variables) | set(db.variables))
    for n in names:
        if n not in da.variables or n not in db.variables:
            diffs.append(f"variable {n} only in {'after' if n not in da.variables else 'before'}")
            continue
        va, vb = da.variables[n], db.variables[n]
        if va.dims != vb.dims or va.shape != vb.shape:
            diffs.append(f"{n}: dims/shape {va.dims}{va.shape} != {vb.dims}{vb.shape}")
            continue
        if va.dtype != vb.dtype:
            infos.append(f"INFO {n}: dtype {va.dtype} -> {vb.dtype}")
        d = _array_diff(va.values, vb.values)
        worst = worst if isinstance(d, str) else max(worst, d)
        if isinstance(d, str) or d > rtol:
            diffs.append(f"{n}: " + (d if isinstance(d, str) else f"max rel diff {d:.3g} > rtol"))
        _attrs_diff(n, va.attrs, vb.attrs, rtol, diffs, infos, renamed)
    return diffs, infos, f"{len(names)} variables, max rel diff {worst:.3g}"


def compare_file(pa, pb, rtol):
    """(differences, infos, summary) for one pair of files, by type."""
    if pa.suffix == ".nc":
        return compare_nc(pa, pb, rtol)
    if pa.suffix == ".json":
        ja, jb = json.loads(pa.read_text()), json.loads(pb.read_text())
        infos = []
        if pa.name == "manifest.json":  # its settings and file keys: INFO (new keys expected)
            sa, sb = ja.pop("settings", {}), jb.pop("settings", {})
            fa, fb = ja.pop("files", {}), jb.pop("files", {})
            d = _json_diff(sa, sb, rtol)
            if d:
                infos.append(f"INFO settings: {'; '.join(d)[:300]}")
            if sorted(fa.values()) != sorted(fb.values()):
                infos.append(f"INFO file names {sorted(fa.values())} -> {sorted(fb.values())}")
        return _json_diff(ja, jb, rtol), infos, "JSON"
    if pa.suffix == ".csv":
        return ([] if pa.read_bytes() == pb.read_bytes() else ["bytes differ"]), [], "bytes"
    ha, hb = (hashlib.sha256(p.read_bytes()).hexdigest() for p in (pa, pb))
    return ([] if ha == hb else [f"sha256 {ha[:12]} != {hb[:12]}"]), [], f"sha256 {ha[:12]}"


def _wanted(p):
    return p.is_file() and (p.suffix in (".nc", ".csv") or p.name.startswith("video.")
                            or (p.suffix == ".json" and p.name not in SKIP_JSON))


def compare(before, after, profile, rtol):
    ROOTS[:] = [str(Path(before).resolve()), str(Path(after).resolve())]
    roots = [Path(r) if profile == "full" else Path(r) / profile for r in (before, after)]
    if not all(r.is_dir() for r in roots):
        sys.exit(f"error: {' or '.join(str(r) for r in roots if not r.is_dir())} is not a folder")
    cases = sorted({p.name for r in roots for p in r.iterdir() if p.is_dir()
                    and not (profile == "full" and p.name == "quick")})
    n = ok = bad = missing = 0
    for case in cases:
        ca, cb = (r / case for r in roots)
        files = sorted({p.name for c in (ca, cb) if c.is_dir() for p in c.iterdir() if _wanted(p)})
        for f in files:
            n += 1
            pa, pb = ca / f, cb / f
            if not (pa.exists() and pb.exists()):
                missing += 1
                print(f"{case}/{f}: "
                      + ("MISSING (before only)" if pa.exists() else "NEW (after only)"))
                continue
            try:
                diffs, infos, summary = compare_file(pa, pb, rtol)
            except Exception as e:  # unreadable / half-written file
                diffs, infos, summary = [f"ERROR {type(e).__name__}: {e}"], [], "unreadable"
            ok, bad = ok + (not diffs), bad + bool(diffs)
            print(f"{case}/{f}: {'DIFF' if diffs else 'OK'} ({summary})")
            for line in diffs + infos:
                print(f"    {line}")
    print(f"compared {n} files in {len(cases)} cases: {ok} identical to rtol, "
          f"{bad} differ, {missing} missing/new")
    return 1 if bad or missing else 0


def run(out_dir, profile, jobs):
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               NUMBA_NUM_THREADS="1", TRUSSNB_OUTPUTS=str(Path(out_dir).resolve()))
    cmd = [sys.executable, "-m", "trussnb", "batch", "--profile", profile, "--quiet",
           "--jobs", str(jobs)]
    print("running:", " ".join(cmd), f"(TRUSSNB_OUTPUTS={env['TRUSSNB_OUTPUTS']})", flush=True)
    return subprocess.call(cmd, env=env, cwd=Path(__file__).resolve().parents[1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", nargs="?", help="output root (TRUSSNB_OUTPUTS) of the reference run")
    ap.add_argument("after", nargs="?", help="output root of the run to check")
    ap.add_argument("--run", metavar="OUT_DIR", help="run the batch into OUT_DIR and exit")
    ap.add_argument("--profile", default="quick", choices=["quick", "full"])
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    if bool(a.run) == bool(a.before and a.after) or (a.run and a.before):
        ap.error("give BEFORE_DIR AFTER_DIR, or --run OUT_DIR")
    if a.run:
        return run(a.run, a.profile, a.jobs)
    return compare(a.before, a.after, a.profile, a.rtol)


if __name__ == "__main__":
    sys.exit(main())

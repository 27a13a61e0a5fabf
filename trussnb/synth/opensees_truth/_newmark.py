"""OpenSees's Newmark integration of one force set, recorded to a binary file, and
the worker processes that integrate the two sets at once (each a fresh interpreter:
``python -m trussnb.synth.opensees_truth JOB``, this package's ``__main__``)."""
from __future__ import annotations

import os
import resource
import time
from pathlib import Path

import numpy as np

from trussnb.synth._opensees import ops
from trussnb.synth.opensees_truth._model import FieldModel

__all__ = ["newmark_analysis"]

_ROW_DTYPE = lambda n_cols: np.dtype([("v", "<f8", (n_cols,)), ("nl", "S1")])  # noqa: E731


def newmark_analysis(o, dt: float, system: str = "SparseGeneral") -> float:
    """Set up OpenSees's transient analysis as the field truth uses it.

    Newmark average acceleration (γ = 1/2, β = 1/4: unconditionally stable,
    no numerical damping, period error ≈ (ω Δt)² / 12), the ``Linear``
    algorithm factorising the effective stiffness once (the model is linear
    and Δt constant), RCM numbering, plain constraints. Any previous analysis
    is wiped; the domain's state (u, v, a) is kept.

    Parameters
    ----------
    o : module
        ``openseespy.opensees`` with the model built.
    dt : float
        Time step [s].
    system : str, optional
        OpenSees system of equations.

    Returns
    -------
    dt : float
        The step, for ``o.analyze(n, dt)``.
    """
    o.wipeAnalysis()
    o.constraints("Plain")
    o.numberer("RCM")
    o.system(system)
    o.algorithm("Linear", "-factorOnce")
    o.integrator("Newmark", 0.5, 0.25)
    o.analysis("Transient")
    return dt


def _run_set(model: FieldModel, forces: dict, dt: float, n_coarse: int, coarse: int,
             n_fine_warm: int, n_rec: int, path: str) -> dict:
    """Newmark response of ``model`` to one force set; records every node's 6 DOF to ``path``.

    The OpenSees binary Node recorder writes one row per committed step:
    n_nodes × 6 float64 values and a newline byte. Runs in this process's
    OpenSees domain (a worker process when run in parallel).
    """
    t0 = time.perf_counter()
    o = ops()
    model.build(o)
    alpha, beta = model.rayleigh
    o.rayleigh(alpha, beta, 0.0, 0.0)        # C = α M + β K (K current = initial: linear)
    series = forces["series"]
    for tag, loads in enumerate(forces["loads"], 1):
        o.timeSeries("Path", tag, "-dt", dt, "-values", *series[:, tag - 1].tolist())
        o.pattern("Plain", tag, tag)
        for node, fx, fy, fz in loads:
            o.load(node, fx, fy, fz, 0.0, 0.0, 0.0)
    t_setup = time.perf_counter() - t0

    t1, c1 = time.perf_counter(), time.process_time()
    if n_coarse and o.analyze(n_coarse, newmark_analysis(o, coarse * dt, model.options.system)):
        raise RuntimeError("OpenSees failed in the coarse warm-up")
    newmark_analysis(o, dt, model.options.system)   # one factorisation: fine warm-up and record
    if n_fine_warm and o.analyze(n_fine_warm, dt) != 0:
        raise RuntimeError("OpenSees failed in the warm-up")
    o.recorder("Node", "-binary", path, "-node", *range(1, model.n_nodes + 1),
               "-dof", 1, 2, 3, 4, 5, 6, "disp")
    if o.analyze(n_rec, dt) != 0:
        raise RuntimeError("OpenSees failed in the record")
    t_end = o.getTime()
    o.wipe()                     # closes the recorder's file
    t2, c2 = time.perf_counter(), time.process_time()
    return {"setup_s": t_setup, "integration_s": t2 - t1, "integration_cpu_s": c2 - c1,
            "end_time": t_end,
            "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}


def _run_parallel(jobs, tmp: str) -> list[dict]:
    """Run :func:`_run_set` for each job in its own fresh interpreter, all at once.

    Each job is pickled to ``tmp`` and run by ``python -m
    trussnb.synth.opensees_truth JOB`` (one OpenSees domain per process; a
    fresh interpreter, so the caller's ``__main__`` is never re-imported).
    """
    import pickle
    import subprocess
    import sys

    import trussnb
    env = dict(os.environ)
    root = str(Path(trussnb.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in [env.get("PYTHONPATH")] if p])
    procs = []
    for k, job in enumerate(jobs):
        jp = Path(tmp) / f"job{k}.pkl"
        jp.write_bytes(pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL))
        with open(jp.with_suffix(".err"), "wb") as err:    # a file: a full pipe would block
            procs.append((jp, subprocess.Popen(
                [sys.executable, "-m", "trussnb.synth.opensees_truth", str(jp)], env=env,
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err)))
    info, errors = [], []
    try:
        for jp, proc in procs:
            proc.wait()
            out = jp.with_suffix(".out")
            if proc.returncode != 0 or not out.exists():
                errors.append(jp.with_suffix(".err").read_text(errors="replace")[-2000:])
            else:
                info.append(pickle.loads(out.read_bytes()))
    finally:                     # interrupted: stop the workers this call started
        for _, proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    if errors:
        raise RuntimeError("an OpenSees worker failed:\n" + "\n".join(errors))
    return info


def _worker_main(job_path: str) -> None:
    """Entry of a worker process: run the pickled job, pickle its info beside it."""
    import pickle
    jp = Path(job_path)
    info = _run_set(*pickle.loads(jp.read_bytes()))
    jp.with_suffix(".out").write_bytes(pickle.dumps(info))

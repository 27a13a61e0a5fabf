"""The same numbers on every machine: one instruction set for the numerical libraries.

numpy, OpenBLAS, OpenCV and numba choose their SIMD code paths at run time from the
CPU they find. On a machine with AVX-512 they take other paths than on one with AVX2
alone, and those paths round differently in the last bits (numpy's transcendental
functions, OpenBLAS's kernels, OpenCV's resampling and JPEG coding). A seeded case is
chaotic in those bits: a truth that differs by 1e-10 renders a pixel that rounds the
other way, a feature is picked elsewhere, and Table 3 moves by tens of per cent.

:func:`pin_environment` therefore asks every library for the AVX2 + FMA paths (the
x86-64-v3 level) on any x86-64 machine that has them, through the environment
variables each reads when it loads:

=============================  ================================================
``NPY_DISABLE_CPU_FEATURES``   numpy: no AVX-512 dispatch (X86_V4 and above)
``OPENBLAS_CORETYPE``          OpenBLAS: the Haswell kernels
``OPENCV_CPU_DISABLE``         OpenCV: no AVX-512 dispatch
``NUMBA_CPU_NAME``             numba: code for Haswell, not the host CPU
=============================  ================================================

They must be set before the libraries are imported: ``trussnb/__init__.py`` calls
this first (before numpy), so ``python -m trussnb`` and the kernels the batch starts
(which inherit the environment) are pinned; ``run.sh`` exports the same variables
(``python trussnb/_reproducible.py`` prints them) for JupyterLab and the tests. A
value already in the environment is kept; ``TRUSSNB_NATIVE_SIMD=1`` keeps every
library's own choice.

Threads: BLAS runs on one thread (:data:`THREADS`), because OpenBLAS's threaded
reductions round with the thread count; numba's and OpenCV's threads and the render
processes give the same bits with one or two (``tests/integration/test_reproducible.py`` runs a
case both ways). A batch is parallel over cases, not inside a BLAS call.

Limits: a CPU without AVX2 and FMA (before 2013) is left alone and may differ in the
last bits; so may another operating system's builds of the same libraries.

This module imports nothing but the standard library.
"""
from __future__ import annotations

import os
import sys

__all__ = ["PINS", "THREADS", "pin_environment", "cpu_has_avx2"]

#: The environment variables and values of the pinned instruction set.
PINS = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Haswell",
    "OPENCV_CPU_DISABLE": "AVX512-SKX,AVX512-CLX",
    "NUMBA_CPU_NAME": "haswell",
}
#: BLAS and OpenMP threads: one. OpenBLAS's threaded reductions change the last bits
#: with the thread count (measured on a quick case: the truth by 1e-11, the tables by
#: 1e-10 between one and two threads); numba's and OpenCV's threads do not.
THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def cpu_has_avx2(cpuinfo: str = "/proc/cpuinfo") -> bool:
    """Whether this (Linux, x86-64) machine has AVX2 and FMA, the pinned level's base.

    Parameters
    ----------
    cpuinfo : str, optional
        The file listing the CPU's ``flags``.

    Returns
    -------
    bool
        Its first ``flags`` line has ``avx2`` and ``fma``; False if the file cannot be
        read or has no such line.
    """
    try:
        with open(cpuinfo) as fh:
            for line in fh:
                if line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
                    return {"avx2", "fma"} <= flags
    except OSError:
        pass
    return False


def pin_environment(environ=None) -> dict:
    """Set :data:`PINS` in ``environ`` (default ``os.environ``) where not already set.

    Parameters
    ----------
    environ : mutable mapping, optional
        The environment to change.

    Returns
    -------
    dict
        The variables this call set (none when ``TRUSSNB_NATIVE_SIMD`` is set or
        every one was set before; the threads alone on a machine without AVX2 and
        FMA).
    """
    env = os.environ if environ is None else environ
    if env.get("TRUSSNB_NATIVE_SIMD"):
        return {}
    pins = {**(PINS if cpu_has_avx2() else {}), **THREADS}
    done = {}
    for key, value in pins.items():
        if key not in env:
            env[key] = value
            done[key] = value
    return done


if __name__ == "__main__":   # run.sh: `eval "$(python trussnb/_reproducible.py)"`
    env: dict = dict(os.environ)
    pin_environment(env)
    for key in (*PINS, *THREADS):
        if key in env:
            sys.stdout.write(f"export {key}='{env[key]}'\n")

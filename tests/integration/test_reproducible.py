"""The same numbers on any machine, load and thread count (trussnb/_reproducible.py).

Measured before the pins, on one quick undamaged case: asking numpy, OpenBLAS and
OpenCV for their AVX2 paths on this AVX-512 machine moved the truth by 2e-10, changed
the video's bytes and Table 3 by up to 48 %; one BLAS thread instead of two moved the
truth by 1e-11. These tests check that the pins reach the libraries and that the
threads the pipeline still uses (numba, OpenCV, the render processes) change no bit.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from trussnb._reproducible import PINS, THREADS, cpu_has_avx2
from trussnb.io.paths import PROJ_ROOT as ROOT


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in PINS and k not in THREADS}
    env.update(extra)
    return env


def test_importing_trussnb_first_pins_every_library():
    code = ("import trussnb, numpy, cv2, numba, json\n"
            "from numpy._core._multiarray_umath import __cpu_features__ as f\n"
            "import os\n"
            "print(json.dumps({'v4': f.get('X86_V4', False), 'cv': cv2.getCPUFeaturesLine(),\n"
            "  'numba': numba.config.CPU_NAME, 'env': {k: os.environ.get(k) for k in %r}}))"
            % (list(PINS) + list(THREADS),))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_clean_env(), cwd=ROOT, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["env"]["OPENBLAS_NUM_THREADS"] == "1"
    if not cpu_has_avx2():
        pytest.skip("no AVX2/FMA: the instruction-set pins do not apply on this machine")
    assert got["env"] == {**PINS, **THREADS}
    assert got["v4"] is False                                    # numpy: no AVX-512 loops
    active = [t for t in got["cv"].split() if t.startswith("*") and not t.endswith("?")]
    assert not [t for t in active if "AVX512" in t], got["cv"]   # OpenCV: none dispatched
    assert got["numba"] == "haswell"
    # a user's own choice is kept
    out = subprocess.run([sys.executable, "-c", "import trussnb, os; "
                          "print(os.environ['OPENBLAS_NUM_THREADS'])"],
                         capture_output=True, text=True, cwd=ROOT, check=True,
                         env=_clean_env(OPENBLAS_NUM_THREADS="2"))
    assert out.stdout.strip() == "2"


_RUN = """
import sys
from pathlib import Path
import cv2
from trussnb.io.params import load_params
from trussnb.stages.table import STAGES
from trussnb.synth.pbgm import generate_case
folder, jobs = Path(sys.argv[1]), int(sys.argv[2])
cv2.setNumThreads(jobs)
p = load_params("undamaged", "quick").replace(**{"video.duration_s": 1.0, "modal.bootstrap": 10})
generate_case(p, folder, jobs=jobs, progress=False)
for row in STAGES:
    if row.layer == "measure" and row.notebook[:2] <= "05" and row.runs_on(True):
        row.load()(p, folder)
"""


@pytest.mark.slow
def test_a_case_gives_the_same_datasets_with_one_and_two_threads(tmp_path):
    """Stages 00-05 of a short quick case, once with one thread and one render process and
    once with two of each (numba, OpenCV), in fresh processes: every dataset and the
    video identical to the bit."""
    runs = {}
    for n in (1, 2):
        folder = tmp_path / f"threads{n}" / "undamaged"
        env = _clean_env(NUMBA_NUM_THREADS=str(n), OPENCV_FOR_THREADS_NUM=str(n),
                         TRUSSNB_OUTPUTS=str(tmp_path / f"threads{n}"))
        out = subprocess.run([sys.executable, "-c", _RUN, str(folder), str(n)], env=env,
                             cwd=ROOT, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr[-3000:]
        runs[n] = folder
    names = sorted(p.name for p in runs[1].glob("*.nc"))
    assert {"truth.nc", "tracking.nc", "displacement.nc", "modal_id.nc"} <= set(names)
    assert names == sorted(p.name for p in runs[2].glob("*.nc"))
    for name in names:
        a, b = (xr.open_dataset(r / name, engine="h5netcdf") for r in (runs[1], runs[2]))
        for v in a.variables:
            x, y = a[v].values, b[v].values
            if x.dtype.kind in "fc":
                assert np.array_equal(x, y, equal_nan=True), f"{name}:{v} differs"
            else:
                assert np.array_equal(x, y), f"{name}:{v} differs"
        a.close(), b.close()
    v1, v2 = (next(r.glob("video.*")).read_bytes() for r in (runs[1], runs[2]))
    assert v1 == v2

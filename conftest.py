"""Project-wide pytest set-up (tests/ and the notebooks under nbval).

* Everything is written to a fresh temporary output folder unless
  ``TRUSSNB_OUTPUTS`` is set, so a test run neither reads nor overwrites
  the results in ``outputs/``.
* The notebooks' sources are jupytext scripts (``notebooks/NN_name.py``):
  with ``--nbval-lax`` each is converted to a temporary ``.ipynb`` and
  collected by nbval, which executes every cell.
* Tests marked ``after_notebooks`` read the datasets those executed
  notebooks wrote; they are moved after the notebooks.
* The suite runs on **tune seeds** (issue 15): unless ``TRUSSNB_PARAMS`` is
  set, it reads a copy of ``params/`` whose ``seeds.role`` is ``tune``. A
  test's threshold is a choice made by looking at the truth, so it is made
  on the seeds no reported number uses; the batch (``./run.sh main``) runs
  the report seeds.
* The numerical libraries are pinned (``trussnb/_reproducible.py``) before any test
  module or ``tests/conftest.py`` imports numpy, so a bare ``python -m pytest`` runs
  on the instruction set and the one BLAS thread ``./run.sh test`` exports. Unpinned,
  OpenBLAS ran two threads per process; on a loaded two-core machine that made the
  localisation screen about 25 times slower (98 s against 3.7 s), and the last bits
  could differ from ``./run.sh test``'s.
* Tiers: ``tests/unit/<subpackage>/`` mirrors the package, ``tests/integration/``
  runs stages, the batch and the README end to end, ``tests/notebooks/`` checks
  what the executed notebooks wrote. Tests of more than about 5 s (measured: a
  test function with its parameters and the module fixture it builds) are marked
  ``slow`` (the notebooks under nbval here, at collection); ``./run.sh test -m
  "not slow"`` is the fast tier.
"""
from trussnb._reproducible import pin_environment

pin_environment()   # first: before numpy is imported (this module is pytest's first conftest)

import os  # noqa: E402
import re  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

_made = None
_params = None
_NOTEBOOK = re.compile(r"\d\d_\w+\.py$")


def pytest_configure(config):
    global _made
    os.environ.setdefault("TRUSSNB_PROGRESS", "0")  # nbval's kernels: no progress bars
    if "TRUSSNB_OUTPUTS" not in os.environ:
        _made = tempfile.mkdtemp(prefix="trussnb-pytest-")
        os.environ["TRUSSNB_OUTPUTS"] = _made
    if "TRUSSNB_PARAMS" not in os.environ:
        global _params
        from trussnb.io.paths import PARAMS_DIR

        _params = tempfile.mkdtemp(prefix="trussnb-pytest-params-")
        dst = Path(_params) / "params"
        shutil.copytree(PARAMS_DIR, dst)
        defaults = dst / "defaults.yaml"
        text = defaults.read_text()
        assert "  role: report " in text, "defaults.yaml: seeds.role is not where conftest expects"
        defaults.write_text(text.replace("  role: report ", "  role: tune   ", 1))
        os.environ["TRUSSNB_PARAMS"] = str(dst)


def pytest_unconfigure(config):
    if _made is not None:
        shutil.rmtree(_made, ignore_errors=True)
        os.environ.pop("TRUSSNB_OUTPUTS", None)
    if _params is not None:
        shutil.rmtree(_params, ignore_errors=True)
        os.environ.pop("TRUSSNB_PARAMS", None)


def pytest_collect_file(file_path, parent):
    opt = parent.config.option
    if not (getattr(opt, "nbval", False) or getattr(opt, "nbval_lax", False)):
        return None
    if file_path.parent.name != "notebooks" or not _NOTEBOOK.match(file_path.name):
        return None
    import nbformat
    from nbval.plugin import IPyNbFile

    from trussnb.run.batch import read_notebook

    folder = Path(os.environ["TRUSSNB_OUTPUTS"]) / ".nbval"
    folder.mkdir(parents=True, exist_ok=True)
    nb = read_notebook(file_path.stem)   # the batch's conversion, so both run the same
    out = folder / f"{file_path.stem}.ipynb"
    nbformat.write(nb, out)
    node = IPyNbFile.from_parent(parent, path=out)
    node.add_marker(pytest.mark.slow)     # its cells inherit it: a notebook runs a stage
    return node


def pytest_collection_modifyitems(session, config, items):
    late = [i for i in items if i.get_closest_marker("after_notebooks")]
    if late:
        items[:] = [i for i in items if i not in late] + late

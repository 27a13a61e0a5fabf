"""The batch: notebooks 00–06 of every case under papermill, then ``07_report``.

``python -m trussnb batch [--profile quick|full] [--cases ...] [--jobs N]``
(SPEC §5). Each notebook is one task; a task runs when the notebooks it
reads from are done:

* notebook k of a case after notebook k−1 of the same case;
* a damaged case's notebook that reads a dataset of the reference case (the
  ``reference_reads`` of :data:`trussnb.stages.table.STAGES`: the geometry
  optimum of Table 2 in 04, the tuned twin of Table 5 in 06) also after the
  reference case's notebook that writes it, as the paper reuses them.

The notebooks' sources are jupytext percent-format scripts
(``notebooks/NN_name.py``); the batch converts each to ``.ipynb`` under
``<outputs>/.notebooks/`` before papermill inspects or runs it.

Tasks run in a local process pool (``--jobs``) or on a Dask distributed
cluster (``--scheduler ADDRESS``; every worker must see the same project,
output and parameter folders). Each executed notebook is saved as
``<case folder>/<notebook>.<case>.ipynb`` beside its datasets. ``--set
section.key=value`` sets a parameter for every case, validated by the
schema like a file's value, and counts in the fingerprint.

Before anything runs, :func:`validate` loads every case's parameters (the
params schema) and checks every notebook parameter the batch would pass
against the notebook's own (``papermill.inspect_notebook``), so a misspelt
name stops the batch at once. A failing notebook fails its case (case,
notebook, cell and error are reported); the other cases go on.

Resuming: a case is skipped when its stamp (``batch.json`` in its folder)
records a *fingerprint* equal to the current one and every output it lists
still exists. The fingerprint hashes the case's resolved parameters, its
notebook parameters, the package and notebook sources and — for a damaged
case — the undamaged case's fingerprint. Content hashes, not file times:
a fresh clone or a ``git checkout`` rewrites every mtime without changing
anything, and an edit that keeps the mtime still counts. A notebook counts by
its cells, not its header, which jupytext rewrites on every save from
JupyterLab.

Interrupting (Ctrl-C): papermill writes each executed notebook to a hidden
partial file beside it, moved over the previous one when the run ends; the
running notebooks are stopped and their partial files removed, only the
cases that started are stamped (``interrupted``), and the next batch resumes.
"""
from __future__ import annotations

# One private module per topic; this __init__ is the API. PROJ_ROOT and NOTEBOOKS_DIR
# live here: the fingerprint and the notebook reader look them up on this package when
# called, so a patch of ``trussnb.run.batch.PROJ_ROOT`` (a test's copy of the project)
# takes effect there.
from trussnb.io.paths import NOTEBOOKS_DIR, PROJ_ROOT  # noqa: F401
from trussnb.stages.table import NOTEBOOKS, REFERENCE_CASE, REPORT
from trussnb.run.batch._errors import BatchError, BatchInterrupted
from trussnb.run.batch._fingerprint import case_fingerprint, code_fingerprint, notebook_content
from trussnb.run.batch._notebooks import (executable_notebook, executed_notebook,
                                         notebook_source, read_notebook)
from trussnb.run.batch._plan import plan
from trussnb.run.batch._run import run_batch
from trussnb.run.batch._stamps import case_outputs, read_stamp, why_rerun, write_stamp
from trussnb.run.batch._summary import CaseSummary, format_summary, report_inputs
from trussnb.run.batch._task import (NotebookTask, TaskResult, failing_line, partial_notebook,
                                    run_notebook)
from trussnb.run.batch._validate import declared_parameters, validate, world_cases, world_of

# the former module's public constants, and private names other code has used
from trussnb.run.batch._fingerprint import NOT_CASE_CODE, RESOURCE_PARAMETERS  # noqa: F401
from trussnb.run.batch._notebooks import EXECUTABLE_DIR  # noqa: F401
from trussnb.run.batch._stamps import STAMP  # noqa: F401
from trussnb.run.batch._task import _first_line  # noqa: F401
from trussnb.run.batch._validate import BATCH_PARAMETERS, SWITCH_RANGES  # noqa: F401

__all__ = ["NOTEBOOKS", "REPORT", "REFERENCE_CASE", "world_cases", "BatchError",
           "BatchInterrupted", "NotebookTask", "partial_notebook", "notebook_content",
           "TaskResult", "CaseSummary", "validate", "plan", "run_batch", "run_notebook",
           "code_fingerprint", "case_outputs", "format_summary", "report_inputs",
           "notebook_source", "read_notebook", "executable_notebook", "executed_notebook",
           "declared_parameters", "case_fingerprint", "why_rerun", "failing_line",
           "read_stamp", "write_stamp", "world_of"]

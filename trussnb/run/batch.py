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

import contextlib
import dataclasses
import difflib
import hashlib
import json
import os
import re
import resource
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from trussnb.io.case import case_file
from trussnb.io.params import CASES, USER_WORLD, load_params, user_case_file, user_cases
from trussnb.io.paths import NOTEBOOKS_DIR, PROJ_ROOT, case_dir, outputs_dir, params_root, profile_dir
from trussnb.stages.table import (NOTEBOOKS, REFERENCE_CASE, REPORT, USER_REPORT, case_datasets,
                                  notebook_needs_reference, optional_datasets)

__all__ = ["NOTEBOOKS", "REPORT", "REFERENCE_CASE", "world_cases", "BatchError",
           "BatchInterrupted", "NotebookTask", "partial_notebook", "notebook_content",
           "TaskResult", "CaseSummary", "validate", "plan", "run_batch", "run_notebook",
           "code_fingerprint", "case_outputs", "format_summary", "report_inputs",
           "notebook_source", "read_notebook", "executable_notebook", "executed_notebook",
           "declared_parameters", "case_fingerprint", "why_rerun", "failing_line",
           "read_stamp", "write_stamp", "world_of"]

#: Parameters the batch sets itself (one value per case; ``overrides`` are the
#: ``--set`` values, the same for every case).
BATCH_PARAMETERS = ("case", "profile", "overrides")
#: Notebook parameters that change how fast, not what: left out of the fingerprint
#: (rendering with 1 or 2 processes gives the same frames bit for bit).
RESOURCE_PARAMETERS = {"00_pbgm": ("jobs",)}
STAMP = "batch.json"
#: Where the batch puts the notebooks it converts from their text sources
#: (inside the output folder, so every Dask worker sees them).
EXECUTABLE_DIR = ".notebooks"


class BatchError(ValueError):
    """The batch cannot start (bad case, parameter or notebook); nothing has run."""


class BatchInterrupted(KeyboardInterrupt):
    """The batch was interrupted (Ctrl-C); what ran is stamped, the rest is not.

    Parameters
    ----------
    done : list of str
        Cases this batch ran to the end (passed or failed), stamped so.
    stopped : list of str
        Cases stopped while running, stamped "interrupted" (rerun next time).
    not_run : list of str
        Cases that never started: their stamps are as before.
    report : str, optional
        The report notebook, when it was the one interrupted.
    """

    def __init__(self, done: Sequence[str], stopped: Sequence[str], not_run: Sequence[str],
                 report: str | None = None):
        self.done, self.stopped, self.not_run = list(done), list(stopped), list(not_run)
        self.report = report
        super().__init__(self.line())

    def line(self) -> str:
        """The one line the command line prints."""
        said = [f"{len(self.done)} case(s) done"]
        if self.stopped:
            said.append(f"{len(self.stopped)} stopped ({', '.join(self.stopped)})")
        if self.report:
            said.append(f"{self.report} not finished (the previous one kept)")
        elif self.not_run:
            said.append(f"the rest ({len(self.not_run)}) not run")
        return f"interrupted: {', '.join(said)}; run again to resume"


def notebook_source(name: str) -> Path:
    """The text source of notebook ``name``: ``notebooks/<name>.py`` (jupytext percent format)."""
    return NOTEBOOKS_DIR / f"{name}.py"


def read_notebook(name: str):
    """Notebook ``name`` read from its text source, as the batch (and nbval) runs it.

    Parameters
    ----------
    name : str
        ``NN_name``; the source is :func:`notebook_source`.

    Returns
    -------
    nbformat.NotebookNode
        The notebook with the batch's kernel (``python3``) and without the
        source's jupytext metadata: ``jupytext.formats`` pairs a notebook with a
        ``.py`` file of the same name beside it, and JupyterLab (through
        jupytext) refuses to open an executed copy whose pair is not there.
        The copies the batch saves are plain notebooks.

    Raises
    ------
    BatchError
        The source does not exist.
    """
    import jupytext

    src = notebook_source(name)
    if not src.exists():
        raise BatchError(f"notebook {src} does not exist")
    nb = jupytext.read(src)
    nb.metadata.pop("jupytext", None)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    return nb


def executable_notebook(name: str) -> Path:
    """``name`` converted to ``.ipynb`` for papermill (jupytext), under the output folder.

    Written when a notebook is about to run (never by :func:`validate`),
    rewritten only when its content changes, atomically, so parallel
    batches and Dask workers never see a half-written file.
    """
    import nbformat

    text = nbformat.writes(read_notebook(name))
    out = outputs_dir() / EXECUTABLE_DIR / f"{name}.ipynb"
    if not out.exists() or out.read_text() != text:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f"{out.name}.{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, out)
    return out


def executed_notebook(notebook: str, case: str | None, profile: str, world: str = "paper"
                      ) -> Path:
    """Where the batch saves an executed notebook: ``<case folder>/NN_name.<case>.ipynb``
    (``<profile folder>/07_report.<profile>.ipynb`` for the report), so that
    executed copies, of different cases and of the source, tell apart in a tab."""
    if case is None:
        return profile_dir(profile, world) / f"{notebook}.{profile}.ipynb"
    return case_dir(case, profile, world) / f"{notebook}.{case}.ipynb"


def world_of(settings: Mapping[str, Any] | None = None) -> str:
    """The world a batch with these ``--set`` values runs in (``world.name``, which
    ``--world`` sets; else the parameter files' value)."""
    if settings and "world.name" in settings:
        return str(settings["world.name"])
    return load_params(REFERENCE_CASE, "quick", overrides=settings).world


def world_cases(world: str) -> tuple[str, ...]:
    """The cases a batch in ``world`` runs by default: Table 1's 11, or the user cases."""
    return user_cases() if world == USER_WORLD else CASES


def case_outputs(case: str, profile: str, world: str = "paper", *, required: bool = False
                 ) -> list[Path]:
    """The files a complete run of ``case`` leaves in its folder.

    Parameters
    ----------
    case, profile, world : str
        The case, its profile and world.
    required : bool
        Only those every complete run leaves: without the datasets a stage
        writes only when it has something to compute
        (:func:`trussnb.stages.table.optional_datasets`).

    Returns
    -------
    list of Path
        The executed notebooks and the datasets of
        :func:`trussnb.stages.table.case_datasets`.
    """
    folder = case_dir(case, profile, world)
    out = [executed_notebook(nb, case, profile, world) for nb in NOTEBOOKS]
    optional = set(optional_datasets(case, world)) if required else set()
    for key in case_datasets(case, world):
        if key in optional:
            continue
        if key == "video":
            out.append(next(iter(sorted(folder.glob("video.*"))), folder / "video"))
        else:
            out.append(case_file(folder, key))
    return out


def declared_parameters(names: Iterable[str]) -> dict[str, dict[str, Any]]:
    """Each notebook's parameters (name -> default source), as papermill reads
    its cell tagged ``parameters``; nothing is written."""
    from papermill.translators import papermill_translators

    out = {}
    for name in names:
        nb = read_notebook(name)
        cells = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
        if not cells:
            raise BatchError(f"{notebook_source(name)}: no cell tagged 'parameters'")
        found = papermill_translators.find_translator("python3", "python").inspect(cells[0])
        out[name] = {p.name: p.default for p in found}
        missing = [p for p in BATCH_PARAMETERS if p not in out[name]]
        if missing:
            raise BatchError(f"{notebook_source(name)}: its parameters cell does not declare "
                             f"{', '.join(missing)}, which the batch sets")
    return out


def _unknown(name: str, known: Iterable[str], where: str) -> BatchError:
    known = sorted(known)
    close = difflib.get_close_matches(name, known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return BatchError(f"{where}: unknown notebook parameter {name!r}{hint}; "
                      f"allowed: {', '.join(known)}")


#: Ranges of notebook switches whose type alone does not say enough.
SWITCH_RANGES = {"jobs": (1, 64)}


def _check_value(name: str, value: Any, default_source: str, where: str) -> None:
    """A notebook switch's value against its declared default's type (and range)."""
    import ast

    try:
        default = ast.literal_eval(default_source)
    except (ValueError, SyntaxError):
        return  # an expression: nothing to compare with
    if default is None:
        return
    kind = type(default)
    ok = (isinstance(value, bool) if kind is bool else
          isinstance(value, (int, float)) and not isinstance(value, bool) if kind is float else
          isinstance(value, int) and not isinstance(value, bool) if kind is int else
          isinstance(value, kind))
    if not ok:
        raise BatchError(f"{where}: {name} is {value!r} ({type(value).__name__}), the notebook "
                         f"declares a {kind.__name__} (default {default!r})")
    lo, hi = SWITCH_RANGES.get(name, (None, None))
    if lo is not None and not lo <= value <= hi:
        raise BatchError(f"{where}: {name} is {value!r}, out of range ({lo} to {hi})")


def validate(cases: Sequence[str], profile: str, overrides: Mapping[str, Any] | None = None,
             *, render_jobs: int | None = None, settings: Mapping[str, Any] | None = None
             ) -> dict[str, dict[str, dict[str, Any]]]:
    """Check everything the batch will pass, before anything runs.

    Parameters
    ----------
    cases : case names (each needs ``params/cases/<case>.yaml``)
    profile : "quick" or "full"
    overrides : notebook parameters for every notebook that declares them
        (``-p NAME=VALUE`` on the command line); each must be declared by at
        least one notebook.
    render_jobs : passed as ``jobs`` to ``00_pbgm`` unless set otherwise.
    settings : params values for every case (``--set section.key=value``,
        dotted keys), set over every parameter file and validated like them.

    Returns
    -------
    {case: {notebook: parameters}} — what papermill will inject.

    Raises
    ------
    BatchError
        Unknown case, a notebook parameter no notebook declares (with the
        closest name), one the batch sets itself, or a value of another type
        than the notebook's default (or out of range).
    ParamsError
        A parameter file breaks the schema (names file and key).
    """
    overrides = dict(overrides or {})
    world = world_of(settings)
    known = world_cases(world)
    unknown_cases = [c for c in cases if c not in known]
    if unknown_cases:
        hint = ("" if world == USER_WORLD or not any(user_case_file(c).exists() for c in unknown_cases)
                else " (a user case runs with --world user)")
        raise BatchError(f"unknown case(s) {', '.join(unknown_cases)} in the {world} world; "
                         f"cases are {', '.join(known) or 'none (make one with new-case)'}{hint}")
    declared = declared_parameters(NOTEBOOKS)
    everything = set().union(*declared.values())
    for name in overrides:
        if name in BATCH_PARAMETERS:
            raise BatchError(f"-p {name}: the batch sets '{name}' itself (use --cases, --profile "
                             f"or --set)")
        if name not in everything:
            raise _unknown(name, everything - set(BATCH_PARAMETERS), "-p")
        for nb in NOTEBOOKS:
            if name in declared[nb]:
                _check_value(name, overrides[name], declared[nb][name], f"-p {name}")
    plans: dict[str, dict[str, dict[str, Any]]] = {}
    for case in cases:
        params = load_params(case, profile, overrides=settings)  # the schema: ParamsError
        for nb, kv in params.notebook_parameters.items():
            if nb not in declared:
                raise BatchError(f"{params.sources[-1]}: 'notebooks.{nb}' is not a batch "
                                 f"notebook ({', '.join(NOTEBOOKS)})")
            for name in kv:
                if name in BATCH_PARAMETERS:
                    raise BatchError(f"{params.sources[-1]}: 'notebooks.{nb}.{name}' is set by "
                                     f"the batch itself")
                if name not in declared[nb]:
                    raise _unknown(name, set(declared[nb]) - set(BATCH_PARAMETERS),
                                   f"{params.sources[-1]}: notebooks.{nb}")
                _check_value(name, kv[name], declared[nb][name],
                             f"{params.sources[-1]}: notebooks.{nb}.{name}")
        plans[case] = {}
        for nb in NOTEBOOKS:
            p: dict[str, Any] = {"case": case, "profile": profile,
                                 "overrides": dict(settings or {})}
            if nb == "00_pbgm" and render_jobs is not None:
                p["jobs"] = render_jobs
            p.update({k: v for k, v in overrides.items() if k in declared[nb]})
            p.update(params.notebook_parameters.get(nb, {}))
            plans[case][nb] = p
    return plans


#: Modules no case notebook runs (the batch itself, the command line and the
#: report's): changing them does not change a case's results.
NOT_CASE_CODE = ("__main__.py", "run/__init__.py", "run/batch.py", "run/cli.py",
                 "evaluate/paper.py", "evaluate/report.py")


def notebook_content(path: Path) -> bytes:
    """What a notebook's text source says, without its header.

    Parameters
    ----------
    path : Path
        A jupytext percent-format script.

    Returns
    -------
    bytes
        Each cell's type, source and tags (``parameters`` is one), as JSON.
        The YAML header (``jupytext.formats``, ``format_version``,
        ``jupytext_version``, the kernelspec) is left out: jupytext rewrites it
        whenever JupyterLab saves the notebook, without changing a cell.
    """
    import jupytext

    nb = jupytext.read(path, fmt="py:percent")
    return json.dumps([[c.cell_type, c.source, sorted(c.metadata.get("tags", []))]
                       for c in nb.cells]).encode()


def code_fingerprint() -> str:
    """Hash of the sources a case's results depend on: the package (less
    :data:`NOT_CASE_CODE`) and the case notebooks' cells (:func:`notebook_content`:
    a save that only rewrites a notebook's header changes nothing)."""
    h = hashlib.sha256()
    pkg = PROJ_ROOT / "trussnb"
    files = sorted(f for f in pkg.rglob("*.py")
                   if f.relative_to(pkg).as_posix() not in NOT_CASE_CODE)
    for f in files:
        h.update(str(f.relative_to(PROJ_ROOT)).encode())
        h.update(f.read_bytes())
    for n in NOTEBOOKS:
        f = notebook_source(n)
        h.update(str(f.relative_to(PROJ_ROOT)).encode())
        h.update(notebook_content(f))
    return h.hexdigest()


def _sha(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def case_fingerprint(case: str, profile: str, plan_: Mapping[str, Any], code: str,
                     reference: str | None, settings: Mapping[str, Any] | None = None
                     ) -> dict[str, str]:
    """The fingerprint of one case's inputs (see the module docstring), with
    its parts, so a rerun can say what changed."""
    plan_ = {nb: {k: v for k, v in kv.items() if k not in RESOURCE_PARAMETERS.get(nb, ())}
             for nb, kv in plan_.items()}
    params = load_params(case, profile, overrides=settings)
    parts = {"parameters": _sha({"params": params.to_dict(),
                                 "notebooks": plan_}),
             "code": code, "reference case": reference or ""}
    if params.world == USER_WORLD:      # the user's files are the case's inputs too
        folder = user_case_file(case).parent
        parts["parameters"] = _sha({"params": parts["parameters"],
                                    "inputs": {f.name: _file_sha(f)
                                               for f in sorted(folder.iterdir()) if f.is_file()}})
    return {"fingerprint": _sha(parts), **parts}


def _file_sha(path: Path) -> str:
    """SHA-256 of a file, read in 1 MiB pieces (a user's video may be gigabytes)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def why_rerun(case: str, profile: str, fp: Mapping[str, str], world: str = "paper"
              ) -> str | None:
    """None if ``case`` is up to date, else why it must run.

    Up to date: its stamp has the fingerprint ``fp``, says its last run
    passed, and the outputs are there — those every complete run leaves
    (:func:`case_outputs` with ``required``) and those the stamp lists (what that
    run wrote).
    """
    s = read_stamp(case, profile, world)
    if not s:
        return "not run before"
    if s.get("fingerprint") != fp["fingerprint"]:
        changed = [k for k in ("parameters", "code", "reference case")
                   if s.get("parts", {}).get(k) != fp[k]]
        return f"{' and '.join(changed) or 'inputs'} changed"
    if s.get("status") != "passed":
        return f"last run {s.get('status', 'unfinished')}"
    listed = set(s.get("outputs") or ())
    required = set(case_outputs(case, profile, world, required=True))
    missing = [f.name for f in case_outputs(case, profile, world)
               if (f in required or f.name in listed) and not f.exists()]
    if missing:
        return f"{len(missing)} output(s) missing ({', '.join(missing[:3])})"
    return None


def report_inputs(profile: str, *, settings: Mapping[str, Any] | None = None,
                  overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Which cases' results the report may show, and why the others are left out.

    A case is shown when its stamp says its last batch run passed with the
    current inputs and code and its outputs exist ("current"), or when it
    has results but no stamp at all: notebooks run by hand, shown marked
    ("by hand"). It is left out when its last run failed or is still
    running, when its inputs or code changed since ("stale"), when outputs
    are missing, or when it never ran.

    ``settings`` and ``overrides`` are the batch's ``--set`` and ``-p``
    values (a case run with them is current only with them).

    Returns
    -------
    dict
        ``cases`` (shown, Table 1 order), ``by_hand`` (shown, marked) and
        ``left_out`` ({case: reason}).
    """
    plans = validate(list(CASES), profile, overrides, settings=settings)
    world = world_of(settings)
    code = code_fingerprint()
    ref = case_fingerprint(REFERENCE_CASE, profile, plans[REFERENCE_CASE], code, None, settings)
    shown, by_hand, left_out = [], [], {}
    for c in CASES:
        has_results = case_file(case_dir(c, profile, world), "table4").exists()
        stamp = read_stamp(c, profile, world)
        if not stamp:
            if has_results:
                shown.append(c)
                by_hand.append(c)
            else:
                left_out[c] = "never run"
            continue
        fp = ref if c == REFERENCE_CASE else case_fingerprint(
            c, profile, plans[c], code, ref["fingerprint"], settings)
        why = why_rerun(c, profile, fp, world)
        if why is None:
            shown.append(c)
        elif stamp.get("status") == "failed":
            f = stamp.get("failure") or {}
            left_out[c] = (f"failed in {f.get('notebook', '?')}: {f.get('error', '')}"[:160])
        elif stamp.get("status") == "running":
            left_out[c] = "running or interrupted"
        elif stamp.get("status") == "interrupted":
            left_out[c] = "interrupted (run the batch again to finish it)"
        else:
            left_out[c] = f"stale: {why} since its last run"
    return {"cases": shown, "by_hand": by_hand, "left_out": left_out}


def read_stamp(case: str, profile: str, world: str = "paper") -> dict:
    """The case's batch stamp (``batch.json``: fingerprint, status, outputs), or {}."""
    f = case_dir(case, profile, world) / STAMP
    try:
        return json.loads(f.read_text())
    except (OSError, ValueError):
        return {}


def write_stamp(case: str, profile: str, *, world: str = "paper", **fields) -> None:
    """Write the case's batch stamp atomically (``fields`` as JSON)."""
    _write_stamp_in(case_dir(case, profile, world), fields)


def _write_stamp_in(folder: Path, fields: Mapping[str, Any]) -> None:
    """:func:`write_stamp` into a case folder given by its path."""
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f"{STAMP}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(fields, indent=1, sort_keys=True, default=str))
    os.replace(tmp, folder / STAMP)


# ----- one task ----------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class NotebookTask:
    """One notebook of one case (or the report, ``case=None``)."""

    case: str | None
    notebook: str
    parameters: dict
    output: str
    needs: tuple[tuple[str | None, str], ...] = ()
    #: The case's "running" stamp, written when this task starts (the case's first
    #: notebook), so that only a case that started is marked running.
    start_stamp: dict | None = None

    @property
    def key(self) -> tuple[str | None, str]:
        return (self.case, self.notebook)


@dataclasses.dataclass
class TaskResult:
    """What running a :class:`NotebookTask` gave."""

    case: str | None
    notebook: str
    ok: bool
    seconds: float = 0.0
    cell: str | None = None       # 'In [n]: first line' of the failing cell
    error: str | None = None      # 'ExceptionName: message'
    skipped: bool = False         # not run because a notebook it needs failed
    peak_rss_mb: float = 0.0      # largest kernel this worker has run so far


def _first_line(source: str) -> str:
    lines = [ln for ln in source.splitlines() if ln.strip()]
    return (lines[0][:70] + "…") if lines and len(lines[0]) > 70 else (lines[0] if lines else "")


_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_CELL_LINE = re.compile(r"Cell In\s*\[\d*\],\s*line (\d+)")


def failing_line(source: str, traceback: Sequence[str]) -> str:
    """The line of a cell that raised: ``line N: <code>``, from IPython's traceback
    ("Cell In[4], line 7"), else the cell's first line (a failure outside the cell's code).

    Parameters
    ----------
    source : str
        The cell's source.
    traceback : sequence of str
        The kernel's traceback lines (ANSI colours allowed).

    Returns
    -------
    str
    """
    text = _ANSI.sub("", "\n".join(traceback or ()))
    found = _CELL_LINE.findall(text)
    lines = source.splitlines()
    if found:
        n = int(found[0])          # the outermost frame: the call in this cell
        if 1 <= n <= len(lines):
            code = lines[n - 1].strip()
            return f"line {n}: " + ((code[:70] + "…") if len(code) > 70 else code)
    return _first_line(source)


@contextlib.contextmanager
def _stderr_to(path: Path):
    """Send this process's standard error (file descriptor 2, inherited by the
    kernel papermill starts) to ``path`` for the duration."""
    sys.stderr.flush()
    saved = os.dup(2)
    with open(path, "w") as fh:
        os.dup2(fh.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)


def partial_notebook(output: str | Path) -> tuple[Path, Path]:
    """Where papermill writes an executed notebook and its kernel log while it runs.

    Hidden files in the same folder (``.NN_name.<case>.partial.ipynb`` and
    ``.log``), moved over the previous executed notebook and log only when the
    run ends (:func:`run_notebook`), so an interrupted run leaves the previous
    ones as they were.
    """
    out = Path(output)
    return (out.with_name(f".{out.stem}.partial.ipynb"),
            out.with_name(f".{out.stem}.partial.log"))


def _publish(task: NotebookTask) -> None:
    """Move a finished run's notebook and log over the previous ones (its
    ``papermill.output_path`` set to where it now is)."""
    import nbformat

    out = Path(task.output)
    nb_tmp, log_tmp = partial_notebook(out)
    if nb_tmp.exists():
        with contextlib.suppress(Exception):    # unreadable: moved as it is
            nb = nbformat.read(nb_tmp, as_version=4)
            if isinstance(nb.metadata.get("papermill"), dict):
                nb.metadata["papermill"]["output_path"] = str(out)
                nbformat.write(nb, nb_tmp)
        os.replace(nb_tmp, out)
    if log_tmp.exists():
        os.replace(log_tmp, out.with_suffix(".log"))


def _discard(task: NotebookTask) -> None:
    """Remove an interrupted run's partial notebook and log."""
    for f in partial_notebook(task.output):
        with contextlib.suppress(FileNotFoundError):
            f.unlink()


def _kill_tree(procs) -> None:
    """End ``procs`` (psutil processes) and every process they started: SIGTERM,
    then SIGKILL after 5 s."""
    import psutil

    everyone = []
    for p in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            everyone += [*p.children(recursive=True), p]
    for p in everyone:
        with contextlib.suppress(psutil.NoSuchProcess):
            p.terminate()
    _, alive = psutil.wait_procs(everyone, timeout=5)
    for p in alive:
        with contextlib.suppress(psutil.NoSuchProcess):
            p.kill()
    psutil.wait_procs(alive, timeout=5)


def run_notebook(task: NotebookTask, env: Mapping[str, str] | None = None,
                 *needed: TaskResult, kernel: str = "python3") -> TaskResult:
    """Execute one notebook with papermill (in this process's worker).

    ``env`` (the output and parameter folders) is set before the kernel
    starts, which inherits it. ``needed`` are the results of the tasks this
    one reads from; if any failed the notebook is not run. Never raises for
    a notebook's own error: it is returned as a failed :class:`TaskResult`.

    The notebook is written to :func:`partial_notebook` while it runs and
    moved to ``task.output`` when the run ends, failed or not. Interrupted
    (KeyboardInterrupt), the kernel it started is ended, the partial files are
    removed — the previous executed notebook stays — and the interrupt is
    raised again.
    """
    import papermill as pm
    import psutil
    from papermill.exceptions import PapermillExecutionError

    bad = [r for r in needed if not r.ok]
    if bad:
        r = bad[0]
        who = f"{r.case} {r.notebook}" if r.case else r.notebook
        return TaskResult(task.case, task.notebook, ok=False, skipped=True,
                          error=f"not run: {who} failed")
    os.environ.update(env or {})
    out = Path(task.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    if task.start_stamp is not None:
        _write_stamp_in(out.parent, {**task.start_stamp, "started": time.time()})
    nb_tmp, log_tmp = partial_notebook(out)
    t0 = time.perf_counter()
    res = TaskResult(task.case, task.notebook, ok=True)
    me = psutil.Process()
    before = {p.pid for p in me.children()}
    try:
        with _stderr_to(log_tmp):  # the kernel's own chatter, per notebook
            pm.execute_notebook(str(executable_notebook(task.notebook)), str(nb_tmp),
                                parameters=dict(task.parameters), kernel_name=kernel,
                                progress_bar=False, log_output=False, cwd=str(NOTEBOOKS_DIR))
    except PapermillExecutionError as exc:
        res.ok = False
        res.cell = f"In [{exc.exec_count}], {failing_line(exc.source, exc.traceback)}"
        res.error = f"{exc.ename}: {exc.evalue}"
    except KeyboardInterrupt:
        _kill_tree([p for p in me.children() if p.pid not in before])   # its kernel
        _discard(task)
        raise
    except Exception as exc:  # kernel died, notebook unreadable, ...
        res.ok = False
        res.error = f"{type(exc).__name__}: {exc}"
    _publish(task)
    res.seconds = time.perf_counter() - t0
    res.peak_rss_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return res


# ----- the plan ----------------------------------------------------------------
@dataclasses.dataclass
class CaseSummary:
    """One case's outcome in a batch: status, notebooks run, kernel seconds, first failure."""

    case: str
    status: str = "pending"           # passed | failed | skipped (up to date) | interrupted
    notebooks_run: int = 0
    seconds: float = 0.0
    failure: TaskResult | None = None


def plan(cases: Sequence[str], profile: str, *, force: bool = False,
         overrides: Mapping[str, Any] | None = None, render_jobs: int | None = None,
         settings: Mapping[str, Any] | None = None
         ) -> tuple[list[NotebookTask], dict[str, dict], list[str]]:
    """The tasks to run, each case's fingerprint, and the cases up to date.

    The reference case is added when a damaged case must run and the
    reference is not up to date, since its results are inputs. Each
    fingerprint has a ``reason`` (None when up to date, "--force" or what
    changed).
    """
    cases = list(dict.fromkeys(cases))
    world = world_of(settings)
    code = code_fingerprint()
    if world == USER_WORLD:   # a user case stands alone, or on its baseline visit
        plans = validate(cases, profile, overrides, render_jobs=render_jobs, settings=settings)
        base = {c: _baseline_of(c, profile, settings) for c in cases}
        lost = {c: b for c, b in base.items() if b and not user_case_file(b).exists()}
        if lost:
            raise BatchError("baseline visits that are not user cases: " + ", ".join(
                f"{c} -> {b}" for c, b in lost.items()))
        fp = {}
        for c in _baselines_first(cases, base):
            ref = fp.get(base[c], {}).get("fingerprint") if base[c] else None
            if base[c] and ref is None:          # not in this batch: its stamp's fingerprint
                ref = (read_stamp(base[c], profile, world) or {}).get("fingerprint", "none")
            fp[c] = case_fingerprint(c, profile, plans[c], code, ref, settings)
        for c, f in fp.items():
            f["reason"] = "--force" if force else why_rerun(c, profile, f, world)
        todo = [c for c in _baselines_first(cases, base) if fp[c]["reason"]]
        tasks = []
        for c in todo:
            for k, nb in enumerate(NOTEBOOKS):
                needs = [(c, NOTEBOOKS[k - 1])] if k else []
                if base[c] in todo and k:    # the baseline's optimum (04) and twin (06) first
                    needs.append((base[c], nb))
                tasks.append(NotebookTask(c, nb, plans[c][nb],
                                          str(executed_notebook(nb, c, profile, world)),
                                          tuple(needs)))
        return tasks, fp, [c for c in cases if c not in todo]
    plans = validate(list(dict.fromkeys([REFERENCE_CASE, *cases])), profile, overrides,
                     render_jobs=render_jobs, settings=settings)
    fp = {REFERENCE_CASE: case_fingerprint(REFERENCE_CASE, profile, plans[REFERENCE_CASE],
                                           code, None, settings)}
    for c in cases:
        if c != REFERENCE_CASE:
            fp[c] = case_fingerprint(c, profile, plans[c], code,
                                     fp[REFERENCE_CASE]["fingerprint"], settings)
    for c, f in fp.items():
        f["reason"] = "--force" if force and c in cases else why_rerun(c, profile, f, world)
    todo = [c for c in cases if fp[c]["reason"]]
    if (REFERENCE_CASE not in todo and any(c != REFERENCE_CASE for c in todo)
            and fp[REFERENCE_CASE]["reason"]):
        todo.insert(0, REFERENCE_CASE)
    elif REFERENCE_CASE in todo:
        todo.remove(REFERENCE_CASE)
        todo.insert(0, REFERENCE_CASE)
    up_to_date = [c for c in cases if c not in todo]
    tasks = []
    for c in todo:
        for k, nb in enumerate(NOTEBOOKS):
            needs = [(c, NOTEBOOKS[k - 1])] if k else []
            if c != REFERENCE_CASE and notebook_needs_reference(nb) and REFERENCE_CASE in todo:
                needs.append((REFERENCE_CASE, nb))
            tasks.append(NotebookTask(c, nb, plans[c][nb],
                                      str(executed_notebook(nb, c, profile, world)),
                                      tuple(needs)))
    return tasks, fp, up_to_date


def _baseline_of(case: str, profile: str, settings) -> str:
    """A user case's ``case.baseline`` ("" for none)."""
    return str(load_params(case, profile, overrides=settings)["case.baseline"])


def _baselines_first(cases: Sequence[str], base: Mapping[str, str]) -> list[str]:
    """``cases`` with each one's baseline (when in ``cases``) before it.

    Raises
    ------
    BatchError
        Baselines that form a cycle.
    """
    out: list[str] = []

    def visit(c, seen=()):
        if c in out:
            return
        if c in seen:
            raise BatchError(f"user cases whose baselines form a cycle: {' -> '.join((*seen, c))}")
        if base.get(c) in cases:
            visit(base[c], (*seen, c))
        out.append(c)
    for c in cases:
        visit(c)
    return out


# ----- executors ---------------------------------------------------------------
def _ignore_interrupts() -> None:
    """Ignore SIGINT in this process (a pool worker: the batch's own process
    handles Ctrl-C, which a terminal sends to every process of the job)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _run_local(tasks: list[NotebookTask], env: dict, jobs: int, kernel: str,
               on_done: Callable[[TaskResult], None]) -> dict:
    """A dependency-ordered local process pool (one kernel per notebook).

    Interrupted (KeyboardInterrupt), it ends the workers and their kernels,
    removes the partial notebooks of the tasks that were running (their
    previous executed notebooks stay) and raises the interrupt again, with
    SIGINT ignored from then on (the caller restores it).
    """
    import multiprocessing as mp

    results: dict = {}
    pending = {t.key: t for t in tasks}
    running: dict = {}
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"),
                               initializer=_ignore_interrupts)
    try:
        while pending or running:
            for key, t in list(pending.items()):
                if len(running) >= jobs:
                    break
                if all(n in results for n in t.needs):
                    needed = [results[n] for n in t.needs]
                    del pending[key]
                    if any(not r.ok for r in needed):  # no need to start a process
                        results[key] = run_notebook(t, env, *needed, kernel=kernel)
                        on_done(results[key])
                        continue
                    running[pool.submit(run_notebook, t, env, *needed, kernel=kernel)] = key
            if not running:
                if pending and not any(all(n in results for n in t.needs)
                                       for t in pending.values()):
                    raise RuntimeError(f"tasks wait on each other: {sorted(pending)}")
                continue
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in done:
                key = running.pop(f)
                try:
                    results[key] = f.result()
                except Exception as exc:  # the worker process itself died
                    results[key] = TaskResult(key[0], key[1], ok=False,
                                              error=f"worker died: {type(exc).__name__}: {exc}")
                on_done(results[key])
    except KeyboardInterrupt:
        if _in_main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C: no half clean-up
        import psutil

        workers = []
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            with contextlib.suppress(psutil.NoSuchProcess):
                workers.append(psutil.Process(proc.pid))
        _kill_tree(workers)
        pool.shutdown(wait=False, cancel_futures=True)
        by_key = {t.key: t for t in tasks}
        for key in running.values():
            _discard(by_key[key])
        raise
    except BaseException:
        pool.shutdown(wait=True)
        raise
    pool.shutdown(wait=True)
    return results


def _run_dask(tasks: list[NotebookTask], env: dict, scheduler, kernel: str,
              on_done: Callable[[TaskResult], None]) -> dict:
    """The same tasks on a Dask distributed cluster; ``scheduler`` is an
    address or a ``distributed.Client``. Dependencies are passed as futures,
    so Dask starts a notebook only when the ones it reads from are done."""
    from distributed import Client, as_completed

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futures, keys = {}, {}
        for t in tasks:
            needed = [futures[n] for n in t.needs]
            name = f"{t.case or 'report'}-{t.notebook}-{os.urandom(4).hex()}"
            fut = client.submit(run_notebook, t, env, *needed, kernel=kernel, key=name,
                                pure=False, retries=0)
            futures[t.key] = fut
            keys[fut.key] = t.key
        results = {}
        try:
            for fut in as_completed(list(futures.values())):
                key = keys[fut.key]
                try:
                    results[key] = fut.result()
                except Exception as exc:
                    results[key] = TaskResult(key[0], key[1], ok=False,
                                              error=f"worker failed: {type(exc).__name__}: {exc}")
                on_done(results[key])
        except KeyboardInterrupt:      # what has not started will not; a running one ends
            if _in_main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)
            client.cancel([f for f in futures.values() if not f.done()])
            raise
        return results
    finally:
        if client is not scheduler:
            client.close()


def run_batch(cases: Sequence[str] | None = None, profile: str = "quick", *, jobs: int = 2,
              force: bool = False, scheduler=None, overrides: Mapping[str, Any] | None = None,
              settings: Mapping[str, Any] | None = None,
              report: bool = True, kernel: str = "python3", progress: bool = True,
              log=print) -> tuple[list[CaseSummary], TaskResult | None, list[TaskResult]]:
    """Run the batch; see the module docstring.

    Returns each requested case's summary, the report's result (None if not
    run) and every task's result. Raises :class:`BatchError` or
    :class:`~trussnb.io.params.ParamsError` before anything runs.

    A case is stamped "running" when its first notebook starts, and with its
    outcome when its last one ends. Interrupted (Ctrl-C, SIGINT), the running
    notebooks are stopped (their previous executed notebooks kept), the cases
    they belong to are stamped "interrupted", the cases that never started
    keep their stamps, and :class:`BatchInterrupted` is raised.
    """
    from tqdm.auto import tqdm

    world = world_of(settings)
    cases = list(cases or world_cases(world))
    if not cases:
        raise BatchError(f"no case to run in the {world} world (make a user case with "
                         f"'python -m trussnb new-case')")
    render_jobs = max(1, (os.cpu_count() or 2) // max(1, jobs)) if scheduler is None else 1
    tasks, fp, up_to_date = plan(cases, profile, force=force, overrides=overrides,
                                 render_jobs=render_jobs, settings=settings)
    env = {"TRUSSNB_OUTPUTS": str(outputs_dir().resolve()),
           "TRUSSNB_PARAMS": str(params_root().resolve()),
           "TRUSSNB_PROGRESS": "0"}  # no half-drawn bars in the saved notebooks
    run_cases = list(dict.fromkeys(t.case for t in tasks))
    summaries = {c: CaseSummary(c) for c in dict.fromkeys([*run_cases, *cases])}
    for c in up_to_date:
        summaries[c].status = "skipped"
    log(f"batch ({profile}{'' if world == 'paper' else ', ' + world + ' world'}): {len(run_cases)} case(s) to run, {len(up_to_date)} up to date"
        + (f" ({', '.join(up_to_date)})" if up_to_date else ""))
    for c in run_cases:
        log(f"  {c}: {fp[c]['reason']}")
    batch_id = os.urandom(8).hex()     # which batch a "running" stamp is from
    first = {}
    for i, t in enumerate(tasks):
        first.setdefault(t.case, i)
    tasks = [dataclasses.replace(t, start_stamp={
        "fingerprint": fp[t.case]["fingerprint"], "parts": _parts(fp[t.case]),
        "status": "running", "batch": batch_id}) if first[t.case] == i else t
        for i, t in enumerate(tasks)]

    def started(case: str) -> float | None:
        s = read_stamp(case, profile, world)
        return s.get("started") if s.get("batch") == batch_id else None

    bar = tqdm(total=len(tasks), unit="notebook", disable=not progress or not tasks,
               desc=f"batch {profile}")
    per_case_left = {c: sum(t.case == c for t in tasks) for c in run_cases}

    def on_done(r: TaskResult) -> None:
        s = summaries[r.case]
        s.seconds += r.seconds
        s.notebooks_run += 0 if r.skipped else 1
        if not r.ok and s.failure is None:
            s.failure = r
        per_case_left[r.case] -= 1
        bar.update(1)
        cases_done = sum(v == 0 for v in per_case_left.values())
        bar.set_postfix_str(f"cases {cases_done}/{len(run_cases)}, last {r.case} {r.notebook}")
        if not r.ok and not r.skipped:
            bar.write(f"FAILED {r.case} {r.notebook} {r.cell or ''}: {r.error}")
        if per_case_left[r.case] == 0:
            s.status = "failed" if s.failure else "passed"
            write_stamp(r.case, profile, world=world, fingerprint=fp[r.case]["fingerprint"],
                        parts=_parts(fp[r.case]), status=s.status,
                        started=started(r.case), finished=time.time(),
                        notebooks_run=s.notebooks_run, seconds=round(s.seconds, 1),
                        failure=dataclasses.asdict(s.failure) if s.failure else None,
                        outputs=[p.name for p in case_outputs(r.case, profile, world)
                                 if p.exists()])

    results: dict = {}
    handler = signal.getsignal(signal.SIGINT) if _in_main_thread() else None
    try:
        if tasks:
            if scheduler is None:
                results = _run_local(tasks, env, jobs, kernel, on_done)
            else:
                results = _run_dask(tasks, env, scheduler, kernel, on_done)
    except KeyboardInterrupt:
        if handler is not None:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            bar.leave = False
            bar.close()
            done = [c for c in run_cases if per_case_left[c] == 0]
            stopped = [c for c in run_cases if per_case_left[c] and started(c) is not None]
            for c in stopped:
                s = summaries[c]
                s.status = "interrupted"
                write_stamp(c, profile, world=world, fingerprint=fp[c]["fingerprint"],
                            parts=_parts(fp[c]), status="interrupted", started=started(c),
                            finished=time.time(), notebooks_run=s.notebooks_run,
                            seconds=round(s.seconds, 1), batch=batch_id)
        finally:
            if handler is not None:
                signal.signal(signal.SIGINT, handler)
        raise BatchInterrupted(done, stopped,
                               [c for c in run_cases if c not in done + stopped]) from None
    bar.close()
    out = [summaries[c] for c in summaries]
    if results:
        peak = max(r.peak_rss_mb for r in results.values())
        log(f"peak memory of a notebook kernel: {peak:.0f} MB")
    rep = None
    if report and world == USER_WORLD:      # the user cases of this batch that passed
        done = [c for c in cases if summaries[c].status in ("passed", "skipped")]
        if not done:
            log(f"no user case passed: {USER_REPORT} not run")
            return out, rep, list(results.values())
        t = NotebookTask(None, USER_REPORT, {"profile": profile, "cases": done},
                         str(executed_notebook(USER_REPORT, None, profile, world)))
        rep = _run_report(t, env, kernel, run_cases)
        return out, rep, list(results.values())
    shown = report_inputs(profile, settings=settings, overrides=overrides) if report else {}
    if report and not shown["cases"]:
        log(f"no case has current results: {REPORT} not run")
    elif report:
        _write_summary(profile, out, world)
        t = NotebookTask(None, REPORT, {"profile": profile, "world": world, **shown},
                         str(executed_notebook(REPORT, None, profile, world)))
        rep = _run_report(t, env, kernel, run_cases)
    return out, rep, list(results.values())


def _run_report(task: NotebookTask, env: Mapping[str, str], kernel: str,
                run_cases: Sequence[str]) -> TaskResult:
    """The report notebook, in this process (:class:`BatchInterrupted` when interrupted,
    the previous executed report kept)."""
    try:
        rep = run_notebook(task, env, kernel=kernel)
    except KeyboardInterrupt:
        raise BatchInterrupted(list(run_cases), [], [], report=task.notebook) from None
    rep.case = None
    return rep


def _parts(fp: Mapping[str, str]) -> dict[str, str]:
    return {k: fp[k] for k in ("parameters", "code", "reference case")}


def _write_summary(profile: str, summaries: list[CaseSummary], world: str = "paper") -> None:
    f = profile_dir(profile, world) / "batch_summary.json"
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(json.dumps([{"case": s.case, "status": s.status,
                              "notebooks_run": s.notebooks_run, "seconds": round(s.seconds, 1),
                              "failure": dataclasses.asdict(s.failure) if s.failure else None}
                             for s in summaries], indent=1))


def format_summary(summaries: list[CaseSummary], report: TaskResult | None) -> str:
    """The end-of-batch table: what passed, what failed and where."""
    lines = [f"{'case':<10} {'status':<8} {'notebooks':>9} {'time [s]':>8}  failure"]
    for s in summaries:
        why = ""
        if s.failure is not None:
            f = s.failure
            why = f"{f.notebook}" + (f" {f.cell}" if f.cell else "") + f": {f.error}"
        lines.append(f"{s.case:<10} {s.status:<8} {s.notebooks_run:>9} {s.seconds:>8.0f}  {why}")
    if report is not None:
        lines.append(f"{report.notebook:<10} {'passed' if report.ok else 'failed':<8} {1:>9} "
                     f"{report.seconds:>8.0f}  "
                     + ("" if report.ok else f"{report.cell or ''}: {report.error}"))
    return "\n".join(lines)

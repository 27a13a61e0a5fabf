"""One task: a notebook of a case run by papermill (:func:`run_notebook`), its result,
the failing line of a failed cell, the partial files of a running notebook."""
from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import resource
import sys
import time
from pathlib import Path
from typing import Mapping, Sequence

from trussnb.run import batch as _pkg  # PROJ_ROOT, NOTEBOOKS_DIR (see __init__)
from trussnb.run.batch._notebooks import executable_notebook
from trussnb.run.batch._stamps import _write_stamp_in

__all__ = ["NotebookTask", "TaskResult", "failing_line", "partial_notebook", "run_notebook"]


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

    Parameters
    ----------
    output : path
        The executed notebook's path (``task.output``).

    Returns
    -------
    notebook, log : Path
        The partial notebook and its log.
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

    Parameters
    ----------
    task : NotebookTask
        The notebook, its case, parameters and output.
    env : mapping, optional
        Environment variables set first.
    *needed : TaskResult
        The results of the tasks it depends on.
    kernel : str, optional
        The Jupyter kernel.

    Returns
    -------
    TaskResult
        Ok or not (the failing cell and error), skipped, time [s] and the peak
        memory of the child processes [MB].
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
                                progress_bar=False, log_output=False,
                                cwd=str(_pkg.NOTEBOOKS_DIR))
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

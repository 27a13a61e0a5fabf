"""The notebooks: their text sources, read as the batch runs them, converted for
papermill, and where their executed copies go."""
from __future__ import annotations

import os
from pathlib import Path

from trussnb.io.paths import case_dir, outputs_dir, profile_dir
from trussnb.run import batch as _pkg  # PROJ_ROOT, NOTEBOOKS_DIR (see __init__)
from trussnb.run.batch._errors import BatchError

__all__ = ["notebook_source", "read_notebook", "executable_notebook", "executed_notebook"]

#: Where the batch puts the notebooks it converts from their text sources
#: (inside the output folder, so every Dask worker sees them).
EXECUTABLE_DIR = ".notebooks"


def notebook_source(name: str) -> Path:
    """The text source of notebook ``name``: ``notebooks/<name>.py`` (jupytext percent format).

    Parameters
    ----------
    name : str
        The notebook (``NN_name``).

    Returns
    -------
    Path
        Its source file (whether it exists or not).
    """
    return _pkg.NOTEBOOKS_DIR / f"{name}.py"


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

    Parameters
    ----------
    name : str
        The notebook (``NN_name``).

    Returns
    -------
    Path
        ``<outputs>/<EXECUTABLE_DIR>/<name>.ipynb``.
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
    executed copies, of different cases and of the source, tell apart in a tab.

    Parameters
    ----------
    notebook : str
        The notebook (``NN_name``).
    case : str or None
        The case; None for a report.
    profile, world : str
        The profile and the world.

    Returns
    -------
    Path
        The executed notebook's path.
    """
    if case is None:
        return profile_dir(profile, world) / f"{notebook}.{profile}.ipynb"
    return case_dir(case, profile, world) / f"{notebook}.{case}.ipynb"

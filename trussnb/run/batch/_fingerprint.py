"""Fingerprints: the hash of a case's inputs (its resolved parameters, its notebook
parameters, the case code and notebooks' cells, the reference case's fingerprint)."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

from trussnb.io.params import USER_WORLD, load_params, user_case_file
from trussnb.stages.table import NOTEBOOKS
from trussnb.run import batch as _pkg  # PROJ_ROOT, NOTEBOOKS_DIR (see __init__)
from trussnb.run.batch._notebooks import notebook_source

__all__ = ["notebook_content", "code_fingerprint", "case_fingerprint"]

#: Notebook parameters that change how fast, not what: left out of the fingerprint
#: (rendering with 1 or 2 processes gives the same frames bit for bit).
RESOURCE_PARAMETERS = {"00_pbgm": ("jobs",)}
#: Modules no case notebook runs (the package's entry, all of ``run/`` — the batch and
#: the command line — and the report's): changing them does not change a case's
#: results. An entry ending in "/" is a folder.
NOT_CASE_CODE = ("__main__.py", "run/", "evaluate/paper.py", "evaluate/report.py")


def _not_case_code(rel: str) -> bool:
    return any(rel.startswith(e) if e.endswith("/") else rel == e for e in NOT_CASE_CODE)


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
    a save that only rewrites a notebook's header changes nothing).

    Returns
    -------
    str
        The SHA-256 hex digest of those files' paths and contents.
    """
    h = hashlib.sha256()
    pkg = _pkg.PROJ_ROOT / "trussnb"
    files = sorted(f for f in pkg.rglob("*.py")
                   if not _not_case_code(f.relative_to(pkg).as_posix()))
    for f in files:
        h.update(str(f.relative_to(_pkg.PROJ_ROOT)).encode())
        h.update(f.read_bytes())
    for n in NOTEBOOKS:
        f = notebook_source(n)
        h.update(str(f.relative_to(_pkg.PROJ_ROOT)).encode())
        h.update(notebook_content(f))
    return h.hexdigest()


def _sha(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def case_fingerprint(case: str, profile: str, plan_: Mapping[str, Any], code: str,
                     reference: str | None, settings: Mapping[str, Any] | None = None
                     ) -> dict[str, str]:
    """The fingerprint of one case's inputs (see the module docstring), with
    its parts, so a rerun can say what changed.

    Parameters
    ----------
    case, profile : str
        The case and the profile.
    plan_ : mapping
        Notebook -> the parameters papermill injects (:func:`validate`); the
        resource parameters (``jobs`` …) are left out of the hash.
    code : str
        :func:`code_fingerprint`.
    reference : str or None
        The reference (or baseline) case's fingerprint; None for the reference case.
    settings : mapping, optional
        The batch's ``--set`` values.

    Returns
    -------
    dict of str to str
        ``fingerprint`` and its parts ``parameters`` (for a user case also its
        input files), ``code`` and ``reference case``.
    """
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

"""Stamps and resuming: a case's ``batch.json`` (fingerprint, status, outputs), the
files a complete run leaves, and why a case must run again."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping

from trussnb.io.case import case_file
from trussnb.io.paths import case_dir
from trussnb.stages.table import NOTEBOOKS, case_datasets, optional_datasets
from trussnb.run.batch._notebooks import executed_notebook

__all__ = ["case_outputs", "why_rerun", "read_stamp", "write_stamp"]

STAMP = "batch.json"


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


def why_rerun(case: str, profile: str, fp: Mapping[str, str], world: str = "paper"
              ) -> str | None:
    """None if ``case`` is up to date, else why it must run.

    Up to date: its stamp has the fingerprint ``fp``, says its last run
    passed, and the outputs are there — those every complete run leaves
    (:func:`case_outputs` with ``required``) and those the stamp lists (what that
    run wrote).

    Parameters
    ----------
    case, profile : str
        The case and the profile.
    fp : mapping
        The case's current :func:`case_fingerprint`.
    world : str, optional
        The world.

    Returns
    -------
    str or None
        "not run before", what changed, the last run's status or the outputs
        missing; None if up to date.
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


def read_stamp(case: str, profile: str, world: str = "paper") -> dict:
    """The case's batch stamp (``batch.json``: fingerprint, status, outputs), or {}.

    Parameters
    ----------
    case, profile : str
        The case and the profile.
    world : str, optional
        The world.

    Returns
    -------
    dict
        The stamp; {} if there is none or it cannot be read.
    """
    f = case_dir(case, profile, world) / STAMP
    try:
        return json.loads(f.read_text())
    except (OSError, ValueError):
        return {}


def write_stamp(case: str, profile: str, *, world: str = "paper", **fields) -> None:
    """Write the case's batch stamp atomically (``fields`` as JSON).

    Parameters
    ----------
    case, profile : str
        The case and the profile.
    world : str, optional
        The world.
    **fields
        The stamp's contents (fingerprint, parts, status, …), replacing the old.
    """
    _write_stamp_in(case_dir(case, profile, world), fields)


def _write_stamp_in(folder: Path, fields: Mapping[str, Any]) -> None:
    """:func:`write_stamp` into a case folder given by its path."""
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f"{STAMP}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(fields, indent=1, sort_keys=True, default=str))
    os.replace(tmp, folder / STAMP)


def _parts(fp: Mapping[str, str]) -> dict[str, str]:
    return {k: fp[k] for k in ("parameters", "code", "reference case")}

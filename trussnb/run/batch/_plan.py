"""The plan: the tasks to run and their dependencies, each case's fingerprint and the
cases up to date (Table 1's cases after the reference case, a user case after its
baseline visit)."""
from __future__ import annotations

from typing import Any, Mapping, Sequence

from trussnb.io.params import USER_WORLD, load_params, user_case_file
from trussnb.stages.table import NOTEBOOKS, REFERENCE_CASE, notebook_needs_reference
from trussnb.run.batch._errors import BatchError
from trussnb.run.batch._fingerprint import case_fingerprint, code_fingerprint
from trussnb.run.batch._notebooks import executed_notebook
from trussnb.run.batch._stamps import read_stamp, why_rerun
from trussnb.run.batch._task import NotebookTask
from trussnb.run.batch._validate import validate, world_of

__all__ = ["plan"]


def plan(cases: Sequence[str], profile: str, *, force: bool = False,
         overrides: Mapping[str, Any] | None = None, render_jobs: int | None = None,
         settings: Mapping[str, Any] | None = None
         ) -> tuple[list[NotebookTask], dict[str, dict], list[str]]:
    """The tasks to run, each case's fingerprint, and the cases up to date.

    The reference case is added when a damaged case must run and the
    reference is not up to date, since its results are inputs. Each
    fingerprint has a ``reason`` (None when up to date, "--force" or what
    changed).

    Parameters
    ----------
    cases : sequence of str
        The cases asked for (duplicates dropped).
    profile : str
        The profile.
    force : bool, optional
        Rerun the asked cases even when up to date.
    overrides : mapping, optional
        The notebooks' run switches (``-p NAME=VALUE``).
    render_jobs : int, optional
        ``00_pbgm``'s ``jobs`` (:func:`validate`).
    settings : mapping, optional
        The batch's ``--set`` values (also the world).

    Returns
    -------
    tasks : list of NotebookTask
        Notebooks 00-06 of each case to run, the reference (or a user case's
        baseline) first, with their dependencies.
    fingerprints : dict of str to dict
        Case -> :func:`case_fingerprint` with its ``reason``.
    up_to_date : list of str
        The asked cases that do not run.

    Raises
    ------
    BatchError
        What :func:`validate` raises, or a user case's baseline that is not a user case.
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

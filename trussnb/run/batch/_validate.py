"""Validation before anything runs: the world and its cases, every case's parameters
(the schema) and every notebook parameter the batch would pass against the notebook's own
(:func:`validate`)."""
from __future__ import annotations

import difflib
from typing import Any, Iterable, Mapping, Sequence

from trussnb.io.params import CASES, USER_WORLD, load_params, user_case_file, user_cases
from trussnb.stages.table import NOTEBOOKS, REFERENCE_CASE
from trussnb.run.batch._errors import BatchError
from trussnb.run.batch._notebooks import notebook_source, read_notebook

__all__ = ["world_of", "world_cases", "declared_parameters", "validate"]

#: Parameters the batch sets itself (one value per case; ``overrides`` are the
#: ``--set`` values, the same for every case).
BATCH_PARAMETERS = ("case", "profile", "overrides")


def world_of(settings: Mapping[str, Any] | None = None) -> str:
    """The world a batch with these ``--set`` values runs in (``world.name``, which
    ``--world`` sets; else the parameter files' value).

    Parameters
    ----------
    settings : mapping, optional
        The batch's ``--set`` values.

    Returns
    -------
    str
        The world's name.
    """
    if settings and "world.name" in settings:
        return str(settings["world.name"])
    return load_params(REFERENCE_CASE, "quick", overrides=settings).world


def world_cases(world: str) -> tuple[str, ...]:
    """The cases a batch in ``world`` runs by default: Table 1's 11, or the user cases.

    Parameters
    ----------
    world : str
        The world.

    Returns
    -------
    tuple of str
        The cases.
    """
    return user_cases() if world == USER_WORLD else CASES


def declared_parameters(names: Iterable[str]) -> dict[str, dict[str, Any]]:
    """Each notebook's parameters (name -> default source), as papermill reads
    its cell tagged ``parameters``; nothing is written.

    Parameters
    ----------
    names : iterable of str
        The notebooks.

    Returns
    -------
    dict of str to dict
        Notebook -> {parameter: its default's source text}.

    Raises
    ------
    BatchError
        A notebook has no ``parameters`` cell, or it does not declare one of the
        parameters the batch sets.
    """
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

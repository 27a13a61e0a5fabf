"""What a batch reports: each case's outcome, the end-of-batch table, the summary file,
and which cases' results the report may show (:func:`report_inputs`)."""
from __future__ import annotations

import dataclasses
import json
from typing import Any, Mapping

from trussnb.io.case import case_file
from trussnb.io.params import CASES
from trussnb.io.paths import case_dir, profile_dir
from trussnb.stages.table import REFERENCE_CASE
from trussnb.run.batch._fingerprint import case_fingerprint, code_fingerprint
from trussnb.run.batch._stamps import read_stamp, why_rerun
from trussnb.run.batch._task import TaskResult
from trussnb.run.batch._validate import validate, world_of

__all__ = ["CaseSummary", "report_inputs", "format_summary"]


@dataclasses.dataclass
class CaseSummary:
    """One case's outcome in a batch: status, notebooks run, kernel seconds, first failure."""

    case: str
    status: str = "pending"           # passed | failed | skipped (up to date) | interrupted
    notebooks_run: int = 0
    seconds: float = 0.0
    failure: TaskResult | None = None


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

    Parameters
    ----------
    profile : str
        The profile.
    settings : mapping, optional
        The batch's ``--set`` values.
    overrides : mapping, optional
        The notebooks' run switches (``-p``).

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


def _write_summary(profile: str, summaries: list[CaseSummary], world: str = "paper") -> None:
    f = profile_dir(profile, world) / "batch_summary.json"
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(json.dumps([{"case": s.case, "status": s.status,
                              "notebooks_run": s.notebooks_run, "seconds": round(s.seconds, 1),
                              "failure": dataclasses.asdict(s.failure) if s.failure else None}
                             for s in summaries], indent=1))


def format_summary(summaries: list[CaseSummary], report: TaskResult | None) -> str:
    """The end-of-batch table: what passed, what failed and where.

    Parameters
    ----------
    summaries : list of CaseSummary
        The cases' outcomes.
    report : TaskResult or None
        The report's result (a last row), if it ran.

    Returns
    -------
    str
        The table: case, status, notebooks run, time [s] and the failure.
    """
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

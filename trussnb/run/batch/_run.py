"""The batch (:func:`run_batch`): plan, stamp, run the tasks locally or on Dask, then
the report."""
from __future__ import annotations

import dataclasses
import os
import signal
import time
from typing import Any, Mapping, Sequence

from trussnb.io.params import USER_WORLD
from trussnb.io.paths import outputs_dir, params_root
from trussnb.stages.table import REPORT, USER_REPORT
from trussnb.run.batch._errors import BatchError, BatchInterrupted
from trussnb.run.batch._executors import _in_main_thread, _run_dask, _run_local
from trussnb.run.batch._notebooks import executed_notebook
from trussnb.run.batch._plan import plan
from trussnb.run.batch._stamps import _parts, case_outputs, read_stamp, write_stamp
from trussnb.run.batch._summary import CaseSummary, _write_summary, report_inputs
from trussnb.run.batch._task import NotebookTask, TaskResult, run_notebook
from trussnb.run.batch._validate import world_cases, world_of

__all__ = ["run_batch"]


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

    Parameters
    ----------
    cases : sequence of str, optional
        The cases (default: the world's, :func:`world_cases`).
    profile : str, optional
        The profile.
    jobs : int, optional
        Notebooks run at once on this machine (local pool); 00_pbgm renders with
        cpu_count // jobs processes (1 on Dask).
    force : bool, optional
        Rerun the cases even when up to date.
    scheduler : str, optional
        A Dask distributed scheduler's address, to run there instead.
    overrides : mapping, optional
        The notebooks' run switches (``-p NAME=VALUE``).
    settings : mapping, optional
        The batch's ``--set`` values.
    report : bool, optional
        Run the report (``07_report``, or ``07_user_report`` in the user world).
    kernel : str, optional
        The Jupyter kernel papermill starts.
    progress : bool, optional
        Show a progress bar.
    log : callable, optional
        Called with each line the batch reports.

    Returns
    -------
    summaries : list of CaseSummary
        One per case run or asked for.
    report : TaskResult or None
        The report's result, None if it did not run.
    results : list of TaskResult
        Every task's result.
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

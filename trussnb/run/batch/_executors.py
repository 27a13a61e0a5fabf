"""The executors: a dependency-ordered local process pool, or a Dask distributed
cluster; both end what they started when interrupted."""
from __future__ import annotations

import contextlib
import os
import signal
import threading
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Callable

from trussnb.run.batch._task import NotebookTask, TaskResult, _discard, _kill_tree, run_notebook

__all__: list[str] = []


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

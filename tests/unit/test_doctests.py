"""The public API's examples run: the Examples section of every call in ``trussnb.__all__``.

Each name of ``trussnb.__all__`` that is a function (``STAGES`` is a table) is looked up
where :mod:`trussnb` imports it from, and the doctests of its own docstring (not of its
whole module) are run. Every one must have an Examples section, pass, and stay small:
the examples write only into temporary folders.
"""
import doctest
import importlib
import inspect
import time

import pytest

import trussnb

CALLS = [n for n in trussnb.__all__ if n != "STAGES"]


def _function(name):
    return getattr(importlib.import_module(trussnb._WHERE[name]), name)


def test_every_call_of_the_api_is_checked():
    assert all(inspect.isfunction(_function(n)) for n in CALLS)
    assert {"load_params", "open_dataset", "write_dataset", "track_video", "identify_modes",
            "identify_multi_setup", "track_points_file", "tracking_settings"} <= set(CALLS)


@pytest.mark.parametrize("name", CALLS)
def test_the_examples_of_the_api_run(name):
    f = _function(name)
    tests = doctest.DocTestFinder(recurse=False).find(f, name, globs={})
    examples = [ex for t in tests for ex in t.examples]
    assert examples, f"{f.__module__}.{name} has no Examples section with doctests"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    t0 = time.perf_counter()
    for t in tests:
        runner.run(t)
    elapsed = time.perf_counter() - t0
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples of {name} failed"
    assert elapsed < 20, f"the examples of {name} took {elapsed:.1f} s"   # < 2 s unloaded

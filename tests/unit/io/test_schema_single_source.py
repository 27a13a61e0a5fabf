"""Every default lives in the parameter schema (``params/defaults.yaml``), once.

A function whose argument stands for a schema key (the key's own name, or a name
the table below maps to it) may not carry that key's default as a literal in its
signature: the value would be a second copy that silently stops matching the day
the schema's changes. Such an argument is required (the stages pass the case's
value) or None with a rule that does not repeat the schema (e.g. the Welch
segment length chosen from the record). A default of 0 is not checked: it is
the "none" of an effect (no readout time, no roll, no allowance), the value a
function has without the schema, not a choice copied from it.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from trussnb.io.params import SCHEMA, schema_defaults

PACKAGE = Path(__file__).resolve().parents[3] / "trussnb"

#: Argument names that stand for a schema key under another name.
ALIASES = {
    "n_boot": ("modal.bootstrap",),
    "level": ("modal.ci_level", "localisation.level"),
    "pop_size": ("calibration.ga_pop_size", "conversion.ga_pop_size"),
    "n_gen": ("calibration.ga_generations", "conversion.ga_generations"),
    "crossover_prob": ("calibration.ga_crossover",),
    "bound_px": ("calibration.ga_bound_px",),
    "fs": ("video.fps",),
    "video_fps": ("video.fps",),
    "rms_m": ("excitation.rms_vertical_m",),
    "subset": ("tracking.roi_size_px",),
    "roi_size": ("tracking.roi_size_px",),
    "win_size": ("tracking.win_size_px",),
    "min_distance": ("tracking.min_distance_px",),
}


def _keys_for(name: str) -> tuple[str, ...]:
    own = tuple(k for k in SCHEMA if k.rsplit(".", 1)[1] == name)
    return tuple(dict.fromkeys(own + ALIASES.get(name, ())))


def _numeric_defaults(tree: ast.AST):
    for node in ast.walk(tree):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        a = node.args
        pos = a.posonlyargs + a.args
        pairs = list(zip(pos[len(pos) - len(a.defaults):], a.defaults))
        pairs += [(x, d) for x, d in zip(a.kwonlyargs, a.kw_defaults) if d is not None]
        for arg, d in pairs:
            if (isinstance(d, ast.Constant) and isinstance(d.value, (int, float))
                    and not isinstance(d.value, bool) and d.value != 0):
                yield node, arg.arg, d.value


def schema_defaults_in_signatures(package: Path = PACKAGE) -> list[str]:
    """``path:line function(arg=value)`` for every signature default that repeats the
    schema's default of the key its argument stands for (keys without a default, a
    case's own, are not checked)."""
    defaults = schema_defaults()
    found = []
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for fn, name, value in _numeric_defaults(tree):
            for key in _keys_for(name):
                d = defaults.get(key)
                if isinstance(d, (int, float)) and not isinstance(d, bool) and d == value:
                    found.append(f"{path.relative_to(package.parent)}:{fn.lineno} "
                                 f"{fn.name}({name}={value!r}) repeats {key}")
    return found


def test_no_signature_repeats_a_schema_default():
    found = schema_defaults_in_signatures()
    assert not found, "defaults repeated outside the schema:\n" + "\n".join(found)


def test_the_check_finds_a_repeated_default(tmp_path):
    """Broken on purpose: a module with ``nperseg=512`` (modal.nperseg's default) and
    ``fs=120.0`` (video.fps's) is caught; an unrelated name with the same value is not."""
    pkg = tmp_path / "trussnb"
    pkg.mkdir()
    (pkg / "m.py").write_text("def f(y, nperseg=512, n_sv=2):\n    pass\n"
                              "def g(y, *, fs=120.0, width=512):\n    pass\n")
    found = schema_defaults_in_signatures(pkg)
    assert [f.split(" ", 1)[1] for f in found] == [
        "f(nperseg=512) repeats modal.nperseg", "g(fs=120.0) repeats video.fps"]


@pytest.mark.parametrize("key", ["modal.nperseg", "video.fps", "modal.bootstrap"])
def test_the_keys_checked_have_numeric_defaults(key):
    assert isinstance(schema_defaults()[key], (int, float))

"""Every public function of the package has numpydoc Parameters and Returns sections.

A public function is a module-level function, or a method of a public class, whose
name has no leading underscore, in any module of ``trussnb/`` (private modules
included: ``identify_modes`` lives in ``method/modal_id/_identify.py``). The
sources are parsed with :mod:`ast`, never imported. Each function needs

* a ``Parameters`` section (or ``Other Parameters``) naming exactly the
  signature's parameters, ``self``/``cls`` aside, when it takes any; grouped
  names (``width, height : int``) count for each; ``*args``/``**kwargs`` may be
  documented under their own name (with or without stars) or by the names
  they accept (``overrides``, ``**kwargs``, a keyword's own name), and then the
  section may name more than the signature;
* a ``Returns`` section (``Yields`` for a generator) when it returns something
  other than None: a ``return`` with a value in its own body, or a return
  annotation other than ``None``/``NoReturn``.

Properties are documented as attributes (numpydoc) and need neither section;
``typing.overload`` stubs are skipped. Run as a script, this module prints the
coverage per subpackage::

    .venv/bin/python -m tests.unit.test_docstrings
"""
from __future__ import annotations

import ast
import inspect
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

PKG = Path(__file__).resolve().parents[2] / "trussnb"

_HEADER = re.compile(r"^-{3,}\s*$")
_NAME = re.compile(r"^\*{0,2}[A-Za-z_]\w*$")
_PARAM_SECTIONS = ("Parameters", "Other Parameters", "Keyword Arguments")
_NOT_A_VALUE = ("None", "NoReturn", "Never")


@dataclass(frozen=True)
class Public:
    """One public function: where it is and what its docstring lacks."""

    path: str                    # relative to the project root, e.g. trussnb/io/video.py
    line: int
    name: str                    # qualified within its module: Class.method or function
    problems: tuple[str, ...]    # empty when the docstring is complete

    def __str__(self) -> str:
        return f"{self.path}:{self.line} {self.name}: {'; '.join(self.problems)}"


def sections(doc: str) -> dict[str, list[str]]:
    """The numpydoc sections of a docstring: title -> its lines (dedented)."""
    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, list[str]] = {}
    current = None
    i = 0
    while i < len(lines):
        if (i + 1 < len(lines) and lines[i].strip() and not lines[i].startswith(" ")
                and _HEADER.match(lines[i + 1])):
            current = lines[i].strip()
            out.setdefault(current, [])
            i += 2
            continue
        if current is not None:
            out[current].append(lines[i])
        i += 1
    return out


def documented_names(lines: list[str]) -> list[str]:
    """The names of a Parameters section's entries (``a, b : int`` gives a and b)."""
    names = []
    for line in lines:
        if not line.strip() or line[0].isspace():
            continue
        head = line.split(" :", 1)[0].split(":", 1)[0] if ":" in line else line
        for part in head.split(","):
            part = part.strip()
            if _NAME.match(part):
                names.append(part)
    return names


def _own_nodes(fn: ast.AST):
    """The nodes of a function's body, not those of functions or classes nested in it."""
    todo = list(ast.iter_child_nodes(fn))
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        yield node
        todo.extend(ast.iter_child_nodes(node))


def _decorators(fn) -> set[str]:
    names = set()
    for d in fn.decorator_list:
        d = d.func if isinstance(d, ast.Call) else d
        names.add(d.attr if isinstance(d, ast.Attribute) else getattr(d, "id", ""))
    return names


def _returns_value(fn) -> bool:
    ann = fn.returns
    if ann is not None:
        text = ast.unparse(ann).strip("'\"")
        if text.split(".")[-1] not in _NOT_A_VALUE:
            return True
    return any(isinstance(n, ast.Return) and n.value is not None
               and not (isinstance(n.value, ast.Constant) and n.value.value is None)
               for n in _own_nodes(fn))


def _is_generator(fn) -> bool:
    return any(isinstance(n, (ast.Yield, ast.YieldFrom)) for n in _own_nodes(fn))


def problems(fn, method: bool) -> tuple[str, ...]:
    """What the docstring of the function node ``fn`` lacks (empty: complete)."""
    deco = _decorators(fn)
    doc = ast.get_docstring(fn)
    if doc is None:
        return ("no docstring",)
    secs = sections(doc)
    out = []
    a = fn.args
    params = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
    if method and "staticmethod" not in deco and params and params[0] in ("self", "cls"):
        params = params[1:]
    star = [p.arg for p in (a.vararg, a.kwarg) if p is not None]
    if params or star:
        if not any(s in secs for s in _PARAM_SECTIONS):
            out.append("missing Parameters")
        else:
            names = [n for s in _PARAM_SECTIONS for n in documented_names(secs.get(s, []))]
            bare = {n.lstrip("*") for n in names}
            extra = sorted(bare - set(params) - set(star))
            missing = [p for p in params if p not in bare]
            missing += [s for s in star if s not in bare and not extra
                        and not any(n.startswith("*") for n in names)]
            if missing:
                out.append("Parameters lacks " + ", ".join(missing))
            if extra and not star:
                out.append("Parameters names " + ", ".join(extra) + " (not in the signature)")
    if _is_generator(fn):
        if "Yields" not in secs and "Returns" not in secs:
            out.append("missing Yields")
    elif _returns_value(fn) and "Returns" not in secs:
        out.append("missing Returns")
    return tuple(out)


def _module_level(body):
    """The statements at module level, also inside if/try blocks."""
    for node in body:
        if isinstance(node, ast.If):
            yield from _module_level(node.body + node.orelse)
        elif isinstance(node, ast.Try):
            yield from _module_level(node.body + node.orelse + node.finalbody
                                     + [s for h in node.handlers for s in h.body])
        else:
            yield node


def public_functions(pkg: Path = PKG) -> list[Public]:
    """Every public function and method of the package, with what its docstring lacks."""
    out = []
    root = pkg.parent
    for path in sorted(pkg.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=rel)
        for node in _module_level(tree.body):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if not node.name.startswith("_") and "overload" not in _decorators(node):
                    out.append(Public(rel, node.lineno, node.name, problems(node, False)))
            elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                for m in node.body:
                    if (isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef))
                            and not m.name.startswith("_")):
                        deco = _decorators(m)
                        if deco & {"property", "cached_property", "setter", "deleter",
                                   "overload"}:
                            continue
                        out.append(Public(rel, m.lineno, f"{node.name}.{m.name}",
                                          problems(m, True)))
    return out


def coverage(functions: list[Public]) -> dict[str, tuple[int, int]]:
    """Per subpackage (io, model, ...; top-level modules under their own name):
    (functions with complete sections, functions)."""
    total, good = Counter(), Counter()
    for f in functions:
        parts = f.path.split("/")
        key = parts[1] if len(parts) > 2 else parts[1].removesuffix(".py")
        total[key] += 1
        good[key] += not f.problems
    return {k: (good[k], total[k]) for k in sorted(total)}


def test_the_checker_reads_numpydoc():
    src = '''
def f(width, height, *, fs=1.0, **kw):
    """Doc.

    Parameters
    ----------
    width, height : int
        Size [px].
    fs : float
        Rate [Hz].
    overrides
        Passed on.

    Returns
    -------
    int
    """
    return width

class C:
    def m(self, a):
        """Doc."""
        return a

    @property
    def p(self):
        """A property."""
        return 1

def g(x):
    """Doc.

    Parameters
    ----------
    y : int
    """
'''
    tree = ast.parse(src)
    f, c, g = tree.body
    assert problems(f, False) == ()
    assert problems(c.body[0], True) == ("missing Parameters", "missing Returns")
    assert problems(g, False) == ("Parameters lacks x", "Parameters names y (not in the signature)")


def test_every_public_function_has_parameters_and_returns_sections():
    functions = public_functions()
    assert len(functions) > 300, len(functions)   # the walk found the package
    offenders = [str(f) for f in functions if f.problems]
    assert not offenders, (f"{len(offenders)} of {len(functions)} public functions lack "
                           "numpydoc sections:\n" + "\n".join(offenders))


if __name__ == "__main__":
    fs = public_functions()
    for k, (g, t) in coverage(fs).items():
        print(f"{k:12s} {g:4d} / {t:4d}  {100 * g / t:5.1f} %")
    g = sum(not f.problems for f in fs)
    print(f"{'all':12s} {g:4d} / {len(fs):4d}  {100 * g / len(fs):5.1f} %")

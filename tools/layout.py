"""The package's modules, their sizes and summaries; docs/layout.md checked against them.

    .venv/bin/python tools/layout.py            # every module: path, lines, summary
    .venv/bin/python tools/layout.py --tree     # the same as a tree in docs/layout.md's format
    .venv/bin/python tools/layout.py --check    # docs/layout.md's tree against the package

A module is every ``.py`` file under ``trussnb/``; a subpackage's ``__init__.py`` is
the subpackage itself (its ``name/`` line in the tree). The summary is the first
paragraph of the module's docstring, on one line. ``--check`` reads the first fenced
block of docs/layout.md (the tree: two spaces a level, a line per module or
subpackage, several modules on one line separated by ``, ``) and exits 1 naming each
module the tree lacks and each entry that names no module; ``--tree`` prints a tree
to start a missing entry from (the tree's own descriptions are written by hand).
The sources are parsed, never imported.
"""
from __future__ import annotations

import argparse
import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "trussnb"
LAYOUT = ROOT / "docs" / "layout.md"

_ENTRY = re.compile(r"^(?P<names>[\w.]+(?:\.py|/)(?:, [\w.]+(?:\.py|/))*)(?:\s+|$)")


@dataclass(frozen=True)
class Module:
    """One module or subpackage of the package."""

    name: str       # its entry in the tree, relative to trussnb/: "io/video.py", "io/"
    lines: int      # line count of the file (a subpackage: of its __init__.py)
    summary: str    # the first paragraph of its docstring, on one line ("" if none)


def summary(path: Path) -> str:
    """The first paragraph of a source file's module docstring, on one line."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    return " ".join(doc.strip().split("\n\n")[0].split())


def modules(pkg: Path = PKG) -> list[Module]:
    """Every module and subpackage of ``pkg``, in tree order (a folder before its files)."""
    out = []
    for path in sorted(pkg.rglob("*.py"), key=lambda p: p.relative_to(pkg).parts):
        if "__pycache__" in path.parts:
            continue
        rel = path.relative_to(pkg).as_posix()
        n = len(path.read_text(encoding="utf-8").splitlines())
        if path.name == "__init__.py":
            rel = rel.removesuffix("__init__.py")      # "io/" (the package itself: "")
        out.append(Module(rel, n, summary(path)))
    return out


def tree_entries(text: str) -> list[str]:
    """The entries under ``trussnb/`` of the first fenced block of a layout text.

    A folder's entry ends with ``/``; ``trussnb/__init__.py`` is listed as ``__init__.py``
    by the tree (it is the package's own entry, ``""``, here too).
    """
    block = text.split("```", 2)[1].splitlines()[1:]
    out, stack = [], []                    # stack: (indent, folder) of the open folders
    for line in block:
        indent = len(line) - len(line.lstrip(" "))
        m = _ENTRY.match(line.strip())
        if not m:
            continue                       # a description's continuation line
        while stack and stack[-1][0] >= indent:
            stack.pop()
        parent = stack[-1][1] if stack else None
        for name in m["names"].split(", "):
            if parent is None:             # top level: trussnb/ itself, or another folder
                path = "" if name == "trussnb/" else None
            else:
                path = parent + name
                if name == "__init__.py":
                    path = parent
            if path is not None:
                out.append(path)
            if name.endswith("/"):
                stack.append((indent, path))
    return out


def check(text: str, pkg: Path = PKG) -> tuple[list[str], list[str]]:
    """(modules of the package the tree lacks, tree entries that name no module)."""
    have = {m.name for m in modules(pkg)}
    listed = set(tree_entries(text))
    missing = [m for m in sorted(have - listed)]
    stale = [e for e in sorted(listed - have)]
    return missing, stale


def tree(pkg: Path = PKG) -> str:
    """The package as a tree in docs/layout.md's format, each line with its summary."""
    mods = modules(pkg)
    lines = ["trussnb/".ljust(19) + mods[0].summary]
    for m in mods[1:]:
        parts = m.name.rstrip("/").split("/")
        depth = len(parts)
        name = parts[-1] + ("/" if m.name.endswith("/") else "")
        lines.append(("  " * depth + name).ljust(19 + 2 * (depth - 1)) + "  " + m.summary)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--tree", action="store_true", help="print the package as a tree")
    g.add_argument("--check", action="store_true",
                   help="check docs/layout.md's tree against the package (exit 1 if not)")
    a = ap.parse_args(argv)
    if a.tree:
        print(tree())
        return 0
    if a.check:
        missing, stale = check(LAYOUT.read_text(encoding="utf-8"))
        for m in missing:
            print(f"docs/layout.md lacks trussnb/{m}")
        for s in stale:
            print(f"docs/layout.md lists trussnb/{s}, which does not exist")
        if not missing and not stale:
            print(f"docs/layout.md lists all {len(modules())} modules of trussnb/")
        return 1 if missing or stale else 0
    mods = modules()
    width = max(len(m.name) for m in mods) + len("trussnb/")
    for m in mods:
        print(f"{('trussnb/' + m.name):{width}s} {m.lines:5d}  {m.summary}")
    print(f"{len(mods)} modules, {sum(m.lines for m in mods)} lines")
    return 0


if __name__ == "__main__":
    sys.exit(main())

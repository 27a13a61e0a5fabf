"""The package's layout (issue 13): import contracts, the stage table, file names, __all__."""
import ast
import importlib
import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from trussnb.io.case import FILES, USER_INPUTS
from trussnb.io.paths import NOTEBOOKS_DIR, PROJ_ROOT
from trussnb.stages import table as st

PKG = PROJ_ROOT / "trussnb"
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(root: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(root))
    return subprocess.run([str(LINT), "--no-cache"], cwd=root, env=env, capture_output=True,
                          text=True, timeout=300)


def test_the_import_contracts_hold():
    r = _lint(PROJ_ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert re.search(r"Contracts: 6 kept, 0 broken", r.stdout), r.stdout


def test_a_stage_importing_the_truth_breaks_a_contract(tmp_path):
    shutil.copytree(PKG, tmp_path / "trussnb", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(PROJ_ROOT / "pyproject.toml", tmp_path)
    with open(tmp_path / "trussnb" / "stages" / "identify.py", "a") as fh:
        fh.write("\nfrom trussnb.evaluate import truth  # noqa: E402  (on purpose)\n")
    r = _lint(tmp_path)
    assert r.returncode != 0
    assert re.search(r"measurement stages \(01-06\) never import the synthetic world or the\s+"
                     r"evaluation BROKEN", r.stdout), r.stdout
    assert "trussnb.stages.identify -> trussnb.evaluate.truth" in r.stdout


def _kind(case):
    return "reference" if st.is_reference(case) else "damaged"


@pytest.mark.parametrize("case", ["undamaged", "damage01"])
def test_every_dataset_a_stage_reads_is_written_by_exactly_one_earlier_stage(case):
    rows = [s for s in st.STAGES if s.runs_on(st.is_reference(case))]
    ref_rows = [s for s in st.STAGES if s.runs_on(True)]
    for i, row in enumerate(rows):
        for key in row.reads:
            writers = [s.name for s in rows[:i] if key in st.writes_of(s, case)]
            assert len(writers) == 1, (case, row.name, key, writers)
        for key in row.reference_reads:
            writers = [s.name for s in ref_rows if key in st.writes_of(s, st.REFERENCE_CASE)]
            assert len(writers) == 1, (row.name, key, writers)
            # ... in an earlier notebook of the reference case, or the same one run first
            assert st.stage(writers[0]).notebook <= row.notebook
    for key in FILES:
        writers = [s.name for s in st.STAGES if key in s.writes + s.reference_writes]
        assert len(writers) == (0 if key in USER_INPUTS else 1), (key, writers)
    assert all(k in USER_INPUTS for s in st.STAGES for k in s.optional_reads)


def test_every_row_names_a_function_of_its_layer_taking_params_and_folder():
    prefix = {"synth": "trussnb.synth.", "measure": "trussnb.stages.",
              "evaluate": "trussnb.evaluate."}
    for row in st.STAGES:
        assert row.function.startswith(prefix[row.layer]), row
        f = row.load()
        names = list(inspect.signature(f).parameters)[:2]
        assert names == ["params", "folder"], (row.name, names)
        assert (NOTEBOOKS_DIR / f"{row.notebook}.py").exists(), row.notebook
    assert st.NOTEBOOKS == tuple(sorted(st.NOTEBOOKS))


def test_the_batch_completeness_check_reads_the_table(monkeypatch):
    from trussnb.io.case import case_file
    from trussnb.io.paths import case_dir
    from trussnb.run import batch

    for case in ("undamaged", "damage03"):
        folder = case_dir(case, "quick")
        want = {folder / f"{nb}.{case}.ipynb" for nb in st.NOTEBOOKS}
        want |= {case_file(folder, k) if k != "video" else folder / "video"
                 for k in st.case_datasets(case)}
        assert set(batch.case_outputs(case, "quick")) == want
    names = [p.name for p in batch.case_outputs("damage03", "quick")]
    assert "twin_damaged.nc" in names and "twin.nc" not in names
    assert "twin.nc" in [p.name for p in batch.case_outputs("undamaged", "quick")]
    monkeypatch.setattr(st, "STAGES", tuple(s for s in st.STAGES if s.name != "twin_damaged"))
    assert "twin_damaged.nc" not in [p.name for p in batch.case_outputs("damage03", "quick")]


def _code_strings(source: str):
    """String constants of a module that are not docstrings."""
    tree = ast.parse(source)
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
            and n.body and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)}
    return [n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_no_dataset_file_name_outside_the_case_folder_module():
    names = set(FILES.values())
    allowed = {PKG / "io" / "case.py"}
    sources = [p for p in PKG.rglob("*.py") if p not in allowed]
    sources += sorted(NOTEBOOKS_DIR.glob("[0-9][0-9]_*.py"))
    found = []
    for path in sources:
        for s in _code_strings(path.read_text()):
            found += [(path.relative_to(PROJ_ROOT).as_posix(), n) for n in names if n in s]
    assert not found, found


def _modules():
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PROJ_ROOT).with_suffix("")
        if rel.name == "__main__":
            continue
        yield ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)


@pytest.mark.parametrize("name", list(_modules()))
def test_all_is_complete(name):
    mod = importlib.import_module(name)
    assert hasattr(mod, "__all__"), name
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert not missing, (name, missing)
    tree = ast.parse(Path(mod.__file__).read_text())
    public = [n.name for n in tree.body
              if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and not n.name.startswith("_")]
    unlisted = [n for n in public if n not in mod.__all__]
    assert not unlisted, (name, unlisted)


def test_the_public_api_is_importable_from_the_package():
    import trussnb

    for n in trussnb.__all__:
        assert getattr(trussnb, n) is not None, n
    assert trussnb.open_dataset.__module__ == "trussnb.io.conventions"
    with pytest.raises(AttributeError):
        trussnb.no_such_thing


def test_no_issue_numbers_in_the_package():
    """A clone cannot see the tracker: the package and notebooks say what a thing is, not
    which issue or session it came from."""
    mention = re.compile(r"(?i)\bissues? \d+|\(issue\b|\bsession \d+")
    sources = sorted(PKG.rglob("*.py")) + sorted(NOTEBOOKS_DIR.rglob("*.py"))
    found = [f"{path.relative_to(PROJ_ROOT).as_posix()}:{i}"
             for path in sources
             for i, line in enumerate(path.read_text().splitlines(), 1) if mention.search(line)]
    assert not found, found

"""Worlds as data and the stage table as the one dispatch (trussnb.io.worlds,
trussnb.stages.table.run_stage / baseline_folder)."""
import re
from pathlib import Path

import pytest
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import PROJ_ROOT, case_dir
from trussnb.io.worlds import WORLDS, world_of
from trussnb.stages import table


class _UserParams:
    """The few fields the dispatch reads of a user case's Params."""

    world, profile = "user", "quick"

    def __init__(self, case, baseline=""):
        self.case, self._baseline = case, baseline

    def __getitem__(self, key):
        assert key == "case.baseline", key
        return self._baseline


def test_a_world_says_what_it_has():
    assert [w for w in WORLDS if world_of(w).truth] == ["paper", "field"]
    assert world_of("user").finds_every_mode and not world_of("field").finds_every_mode
    assert world_of(None).name == "paper"
    assert world_of(load_params("damage01", "quick", world="field")).site_effects
    with pytest.raises(KeyError, match="paper, field, user"):
        world_of("moon")


def test_a_rows_function_is_the_worlds():
    twin = table.stage("twin")
    assert twin.load("paper").__name__ == "tune_twin"
    assert twin.load(world_of("user")).__name__ == "tune_user_twin"
    assert table.stage("pbgm").load("user").__name__ == "import_case"
    assert table.stage("pbgm").load("field").__name__ == "ensure_case"


def test_the_baseline_rule_in_one_place(tmp_outputs):
    folder = case_dir("damage03", "quick")
    p = load_params("damage03", "quick")
    assert table.baseline_folder(p, folder) == folder.parent / "undamaged"
    assert table.baseline_folder(load_params("undamaged", "quick")) is None
    later = _UserParams("bridge_2027", baseline="bridge")
    assert table.baseline_folder(later, tmp_outputs / "x") == case_dir("bridge", "quick", "user")
    assert table.baseline_folder(_UserParams("bridge"), tmp_outputs / "x") is None
    with pytest.raises(FileNotFoundError, match="run notebook 06_twin_tuning on the undamaged"):
        table.baseline_dataset(p, "twin", folder)


def test_a_reference_only_row_on_a_damaged_case_gives_what_it_reuses(tmp_outputs):
    ref = case_dir("undamaged", "quick")
    ds = xr.Dataset({"n_int": ((), 7, cv.attrs("1", "test"))})
    cv.write_dataset(ds, case_file(ref, "geometry_optimisation"))
    got = table.run_stage("geometry_optimisation", load_params("damage04", "quick"))
    assert int(got.n_int) == 7
    # the reference case itself has nothing to reuse from: a damage stage returns None
    assert table.run_stage("damage", load_params("undamaged", "quick")) is None


def test_no_stage_or_notebook_tests_a_world_by_its_name():
    """Stages and notebooks ask the world what it has (world_of(params).truth …)."""
    bad = re.compile(r"world\s*[!=]=|[!=]=\s*USER_WORLD|==\s*['\"](user|paper|field)['\"]")
    hits = []
    for path in [*Path(PROJ_ROOT, "trussnb", "stages").glob("*.py"),
                 *Path(PROJ_ROOT, "notebooks").glob("*.py")]:
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if bad.search(line):
                hits.append(f"{path.relative_to(PROJ_ROOT)}:{k}: {line.strip()}")
    assert not hits, "\n".join(hits)

"""The papermill batch (issue 9): failure isolation, resuming, validation, Dask.

These run real notebooks on the quick profile, in temporary output and
parameter folders, so they are the slowest tests of the suite (a few
minutes on two cores).
"""
import contextlib
import io
import os
import shutil

import numpy as np
import pytest
import yaml

from trussnb.io import conventions as cv
from trussnb.run.batch import (NOTEBOOKS, BatchError, case_outputs, plan, read_stamp, run_batch,
                           validate)
from trussnb.run.cli import main
from trussnb.io.params import ParamsError, _Loader
from trussnb.io.paths import PARAMS_DIR, case_dir

CASES2 = ["undamaged", "damage01"]
COMPARED = ("calibration.nc", "ga_refinement.nc", "tracking.nc", "displacement.nc",
            "table3.nc", "modal_id.nc", "table4.nc", "twin_damaged.nc")


def _edit_yaml(path, change):
    d = yaml.load(path.read_text(), Loader=_Loader) or {}
    change(d)
    path.write_text(yaml.safe_dump(d, sort_keys=False))


@contextlib.contextmanager
def _env(**kv):
    old = {k: os.environ.get(k) for k in kv}
    os.environ.update({k: str(v) for k, v in kv.items()})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _params_copy(root):
    d = root / "params"
    shutil.copytree(PARAMS_DIR, d)
    return d


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """undamaged, damage01 and damage02, where damage02 names a missing video."""
    root = tmp_path_factory.mktemp("batch")
    params = _params_copy(root)
    _edit_yaml(params / "cases" / "damage02.yaml",
               lambda d: d.setdefault("video", {}).update(file="no/such/video.avi"))
    # params values of one case reach the methods (tested below)
    _edit_yaml(params / "cases" / "damage01.yaml",
               lambda d: (d.update(tracking={"detector": "HA", "svd_filter": False}),
                          d.setdefault("quick", {}).update(modal={"nperseg": 240})))
    out = io.StringIO()
    with _env(TRUSSNB_OUTPUTS=root / "outputs", TRUSSNB_PARAMS=params):
        with contextlib.redirect_stdout(out):
            rc = main(["batch", "--profile", "quick", "--cases", *CASES2, "damage02",
                       "--jobs", "2", "--quiet"])
    return {"root": root, "params": params, "rc": rc, "stdout": out.getvalue()}


@contextlib.contextmanager
def _in(run):
    with _env(TRUSSNB_OUTPUTS=run["root"] / "outputs", TRUSSNB_PARAMS=run["params"]):
        yield


@pytest.mark.slow
def test_a_failing_case_fails_alone(first_run):
    assert first_run["rc"] == 1, first_run["stdout"]
    text = first_run["stdout"]
    line = next(ln for ln in text.splitlines() if ln.startswith("damage02"))
    assert "failed" in line and "00_pbgm" in line and "no/such/video.avi" in line
    assert "In [" in line  # the failing cell is named
    assert "2 of 3 cases passed" in text
    with _in(first_run):
        for case in CASES2:
            assert read_stamp(case, "quick")["status"] == "passed"
            missing = [f.name for f in case_outputs(case, "quick") if not f.exists()]
            assert not missing, (case, missing)
        stamp = read_stamp("damage02", "quick")
        assert stamp["status"] == "failed"
        assert stamp["failure"]["notebook"] == "00_pbgm"
        assert stamp["notebooks_run"] == 1  # 01-06 were not started
        assert not (case_dir("damage02", "quick") / "01_calibration.damage02.ipynb").exists()
        # the report ran on the two cases that passed
        assert (case_dir("undamaged", "quick").parent / "07_report.quick.ipynb").exists()


@pytest.mark.slow
def test_a_case_yaml_value_reaches_the_method(first_run):
    import json

    root = first_run["root"] / "outputs" / "quick"
    used = {c: json.loads(cv.open_dataset(root / c / "tracking.nc").attrs["tracking_settings"])
            for c in CASES2}
    assert used["damage01"]["detector"] == "HA" and used["undamaged"]["detector"] == "ME"
    assert not used["damage01"]["svd_filter"] and used["undamaged"]["svd_filter"]
    d01 = cv.open_dataset(root / "damage01" / "tracking.nc")
    assert "svd" not in set(d01.dropped_by.values)     # the filter did not act
    # the tutorial baseline for Table 3's HA columns stays Harris without filters everywhere
    for c in CASES2:
        ha = json.loads(cv.open_dataset(root / c / "tracking_ha_picked.nc")
                        .attrs["tracking_settings"])
        assert ha["detector"] == "HA" and not ha["rmse_filter"] and not ha["svd_filter"]
    # Welch segments of 240 samples at 120 fps: FDD peaks on a 0.5 Hz grid (128: 0.9375 Hz)
    for c, nper in (("damage01", 240), ("undamaged", 128)):
        f = cv.open_dataset(root / c / "modal_id.nc").frequency_fdd.values
        np.testing.assert_allclose(f / (120.0 / nper), np.round(f / (120.0 / nper)), atol=1e-9)
    assert not np.allclose(np.round(f / 0.5), f / 0.5)  # undamaged's 0.9375 Hz grid is another


@pytest.mark.slow
def test_the_report_shows_only_current_results_and_names_the_others(first_run):
    from trussnb.run.batch import report_inputs

    with _in(first_run):
        shown = report_inputs("quick")
        assert shown["cases"] == CASES2 and shown["by_hand"] == []
        assert shown["left_out"]["damage02"].startswith("failed in 00_pbgm")
        assert shown["left_out"]["damage05"] == "never run"
        # the executed report says so too
        rep = (case_dir("undamaged", "quick").parent / "07_report.quick.ipynb").read_text()
        assert "left out: failed in 00_pbgm" in rep and "left out: never run" in rep
        # results without a stamp (notebooks run by hand) are shown, marked
        hand = case_dir("damage03", "quick")
        shutil.copytree(case_dir("damage01", "quick"), hand)
        (hand / "batch.json").unlink()
        case_yaml = first_run["params"] / "cases" / "damage01.yaml"
        saved = case_yaml.read_text()
        try:
            assert report_inputs("quick")["by_hand"] == ["damage03"]
            # a case whose parameters changed since its run is stale, left out
            _edit_yaml(case_yaml, lambda d: d.setdefault("quick", {}).setdefault(
                "tracking", {}).update(max_features=31))
            now = report_inputs("quick")
            assert now["cases"] == ["undamaged", "damage03"]
            assert now["left_out"]["damage01"] == "stale: parameters changed since its last run"
        finally:
            case_yaml.write_text(saved)
            shutil.rmtree(hand)


@pytest.mark.slow
def test_a_second_run_with_nothing_changed_does_nothing(first_run):
    with _in(first_run):
        files = [case_dir(c, "quick") / n for c in CASES2
                 for n in ("displacement.nc", f"03_tracking.{c}.ipynb")]
        before = [f.stat().st_mtime_ns for f in files]
        summaries, rep, results = run_batch(CASES2, "quick", report=False, progress=False,
                                            log=lambda *a: None)
        assert results == [] and rep is None
        assert [s.status for s in summaries] == ["skipped", "skipped"]
        assert [f.stat().st_mtime_ns for f in files] == before


@pytest.mark.slow
def test_changing_one_case_reruns_that_case_only(first_run):
    with _in(first_run):
        case_file = first_run["params"] / "cases" / "damage01.yaml"
        saved = case_file.read_text()
        try:
            # a comment is not a change
            case_file.write_text(saved + "\n# a note\n")
            assert plan(CASES2, "quick")[0] == []
            _edit_yaml(case_file, lambda d: d.setdefault("quick", {}).setdefault(
                "tracking", {}).update(max_features=30))
            tasks, _, up_to_date = plan(CASES2, "quick", render_jobs=2)  # resources: no change
            assert {t.case for t in tasks} == {"damage01"}
            assert [t.notebook for t in tasks] == list(NOTEBOOKS)
            assert up_to_date == ["undamaged"]
        finally:
            case_file.write_text(saved)
        assert plan(CASES2, "quick")[0] == []
        # the undamaged case's results are inputs of every damaged case
        und = first_run["params"] / "cases" / "undamaged.yaml"
        saved = und.read_text()
        try:
            _edit_yaml(und, lambda d: d.setdefault("quick", {}).setdefault(
                "tracking", {}).update(max_features=30))
            assert {t.case for t in plan(["damage01"], "quick")[0]} == set(CASES2)
        finally:
            und.write_text(saved)
        # --force redoes an up-to-date case
        assert {t.case for t in plan(["undamaged"], "quick", force=True)[0]} == {"undamaged"}


def test_a_misspelt_parameter_stops_the_batch_before_anything_runs(tmp_path):
    params = _params_copy(tmp_path)
    outputs = tmp_path / "outputs"
    with _env(TRUSSNB_OUTPUTS=outputs, TRUSSNB_PARAMS=params):
        with pytest.raises(BatchError, match=r"-p: unknown notebook parameter 'jbos' "
                                             r"\(did you mean 'jobs'\?\)"):
            run_batch(CASES2, "quick", overrides={"jbos": 1}, progress=False)
        with pytest.raises(BatchError, match="sets 'case' itself"):
            validate(CASES2, "quick", {"case": "damage03"})
        with pytest.raises(BatchError, match="sets 'overrides' itself"):
            validate(CASES2, "quick", {"overrides": {}})
        # --set: a params value for every case, checked against the schema
        with pytest.raises(ParamsError, match=r"--set: unknown key 'tracking.detectr'"):
            run_batch(CASES2, "quick", settings={"tracking.detectr": "HA"}, progress=False)
        with pytest.raises(ParamsError, match=r"--set: 'tracking.detector' is 'XX', not one of"):
            run_batch(CASES2, "quick", settings={"tracking.detector": "XX"}, progress=False)
        _edit_yaml(params / "cases" / "damage01.yaml",
                   lambda d: d.update(notebooks={"00_pbgm": {"jbos": 1}}))
        with pytest.raises(BatchError, match=r"damage01.yaml: notebooks.00_pbgm: unknown "
                                             r"notebook parameter 'jbos' \(did you mean "
                                             r"'jobs'\?\)"):
            run_batch(CASES2, "quick", progress=False)
        _edit_yaml(params / "cases" / "damage01.yaml",
                   lambda d: d.update(notebooks={}, tracking={"max_featres": 3}))
        with pytest.raises(ParamsError, match="unknown key 'tracking.max_featres'"):
            run_batch(CASES2, "quick", progress=False)
        _edit_yaml(params / "cases" / "damage01.yaml",
                   lambda d: (d.pop("tracking"), d.update(notebooks={"3_tracking": {}})))
        with pytest.raises(ParamsError, match="'3_tracking', which is not a notebook"):
            run_batch(CASES2, "quick", progress=False)
        # a correct notebook parameter reaches the notebooks declaring it; --set every case
        _edit_yaml(params / "cases" / "damage01.yaml",
                   lambda d: d.update(notebooks={"00_pbgm": {"force": True}}))
        plans = validate(CASES2, "quick", {"jobs": 1}, settings={"tracking.detector": "HA"})
        assert plans["damage01"]["00_pbgm"]["force"] is True
        assert "force" not in plans["undamaged"]["00_pbgm"]
        assert plans["damage01"]["00_pbgm"]["jobs"] == 1
        assert "jobs" not in plans["damage01"]["05_modal_id"]
        assert all(p["overrides"] == {"tracking.detector": "HA"}
                   for c in CASES2 for p in plans[c].values())
    assert not outputs.exists()  # nothing ran, nothing was written


@pytest.mark.slow
def test_a_bad_value_stops_the_batch_and_changes_nothing(first_run):
    """Every value is checked before anything is written: the outputs of an
    earlier run keep their file list and times."""
    with _in(first_run):
        root = first_run["root"] / "outputs"
        before = {p: p.stat().st_mtime_ns for p in root.rglob("*")}
        with pytest.raises(ParamsError, match=r"--set: 'tracking.detector' is 'XX', not one of"):
            run_batch(["damage01"], "quick", settings={"tracking.detector": "XX"},
                      progress=False)
        with pytest.raises(ParamsError, match=r"--set: 'modal.nperseg' is 4, out of range"):
            run_batch(["damage01"], "quick", settings={"modal.nperseg": 4}, progress=False)
        with pytest.raises(BatchError, match=r"-p jobs: jobs is 'two' \(str\), the notebook "
                                             r"declares a int"):
            run_batch(["damage01"], "quick", overrides={"jobs": "two"}, progress=False)
        with pytest.raises(BatchError, match=r"-p jobs: jobs is 0, out of range"):
            run_batch(["damage01"], "quick", overrides={"jobs": 0}, progress=False)
        with pytest.raises(BatchError, match=r"-p force: force is 1 \(int\)"):
            run_batch(["damage01"], "quick", overrides={"force": 1}, progress=False)
        assert main(["batch", "--cases", "damage01", "--set", "tracking.svd_min=2"]) == 2
        after = {p: p.stat().st_mtime_ns for p in root.rglob("*")}
        assert after == before


@pytest.mark.slow
def test_the_dask_path_gives_the_same_datasets(first_run, tmp_path):
    from distributed import Client, LocalCluster

    outputs = tmp_path / "outputs"
    with _env(TRUSSNB_OUTPUTS=outputs, TRUSSNB_PARAMS=first_run["params"]):
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            summaries, _, results = run_batch(CASES2, "quick", scheduler=client, report=False,
                                              progress=False, log=lambda *a: None)
        assert [s.status for s in summaries] == ["passed", "passed"], summaries
        assert len(results) == 2 * len(NOTEBOOKS)
    local_root = first_run["root"] / "outputs" / "quick"
    for case in CASES2:
        for name in COMPARED + (("geometry_optimisation.nc", "twin.nc")
                                if case == "undamaged" else ()):
            if name == "twin_damaged.nc" and case == "undamaged":
                continue
            a = cv.open_dataset(local_root / case / name)
            b = cv.open_dataset(outputs / "quick" / case / name)
            assert set(a.data_vars) == set(b.data_vars), (case, name)
            for v in a.data_vars:
                x, y = a[v].values, b[v].values
                if x.dtype.kind in "fc":
                    # equal to rounding: Dask workers run BLAS single-threaded, which
                    # changes the order of floating-point sums (seen: 1e-15 m in 1e-6 m)
                    scale = np.nanmax(np.abs(x)) if np.isfinite(x).any() else 0.0
                    np.testing.assert_allclose(y, x, rtol=1e-9, atol=1e-9 * scale,
                                               equal_nan=True, err_msg=f"{case} {name} {v}")
                else:
                    assert (x == y).all(), (case, name, v)


def test_the_code_fingerprint_follows_the_case_code_only(tmp_path, monkeypatch):
    import trussnb.run.batch as b
    from trussnb.io.paths import NOTEBOOKS_DIR, PROJ_ROOT

    shutil.copytree(PROJ_ROOT / "trussnb", tmp_path / "trussnb",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(NOTEBOOKS_DIR, tmp_path / "notebooks")
    monkeypatch.setattr(b, "PROJ_ROOT", tmp_path)
    monkeypatch.setattr(b, "NOTEBOOKS_DIR", tmp_path / "notebooks")
    h0 = b.code_fingerprint()

    def touch(rel):
        with open(tmp_path / rel, "a") as fh:
            fh.write("\n")

    for rel in ("trussnb/evaluate/report.py", "trussnb/run/batch/_run.py", "trussnb/run/cli.py",
                "notebooks/07_report.py"):
        touch(rel)
        assert b.code_fingerprint() == h0, rel  # the report and the batch: not case code
    touch("trussnb/method/tracking.py")
    h1 = b.code_fingerprint()
    assert h1 != h0
    with open(tmp_path / "notebooks/03_tracking.py", "a") as fh:   # a line of its last cell
        fh.write("x = 1\n")
    assert b.code_fingerprint() != h1


def _copy_code(tmp_path, monkeypatch):
    """The package and the notebooks copied to tmp_path, which the batch's code
    fingerprint then reads."""
    import trussnb.run.batch as b
    from trussnb.io.paths import NOTEBOOKS_DIR, PROJ_ROOT

    shutil.copytree(PROJ_ROOT / "trussnb", tmp_path / "trussnb",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(NOTEBOOKS_DIR, tmp_path / "notebooks")
    monkeypatch.setattr(b, "PROJ_ROOT", tmp_path)
    monkeypatch.setattr(b, "NOTEBOOKS_DIR", tmp_path / "notebooks")
    return b


def test_a_save_that_rewrites_only_the_header_keeps_the_cases_current(tmp_path, monkeypatch):
    """jupytext rewrites a notebook's YAML header on every save from JupyterLab
    (format_version, jupytext_version, the running kernel's display_name): the
    code fingerprint reads the cells, so that is no change; a cell's source or
    tags are."""
    import jupytext

    b = _copy_code(tmp_path, monkeypatch)
    h0 = b.code_fingerprint()
    src = tmp_path / "notebooks" / "03_tracking.py"
    text0 = src.read_text()
    nb = jupytext.read(src)
    nb.metadata["jupytext"]["text_representation"].update(format_version="1.3",
                                                          jupytext_version="1.19.8")
    nb.metadata["kernelspec"]["display_name"] = "Python 3 (ipykernel)"
    jupytext.write(nb, src, fmt="py:percent")
    assert src.read_text() != text0 and "jupytext_version: 1.19.8" in src.read_text()
    assert b.code_fingerprint() == h0
    nb.cells[-1].source += "\nx = 1"
    jupytext.write(nb, src, fmt="py:percent")
    h1 = b.code_fingerprint()
    assert h1 != h0
    cell = next(c for c in nb.cells if "parameters" in c.metadata.get("tags", []))
    cell.metadata["tags"] = []                                 # papermill's parameters cell
    jupytext.write(nb, src, fmt="py:percent")
    assert b.code_fingerprint() not in (h0, h1)


def test_an_executed_copy_is_a_plain_notebook():
    """The notebook the batch executes carries no jupytext pairing (JupyterLab would
    look for its .py beside the executed copy and refuse to open it), and keeps the
    cells, the parameters tag and the batch's kernel."""
    import jupytext

    from trussnb.run.batch import notebook_source, read_notebook

    for name in (*NOTEBOOKS, "07_report"):
        nb = read_notebook(name)
        assert "jupytext" not in nb.metadata, name
        assert nb.metadata["kernelspec"]["name"] == "python3"
        src = jupytext.read(notebook_source(name))
        assert "formats" in src.metadata["jupytext"]    # the source is paired; the copy not
        assert [c.source for c in nb.cells] == [c.source for c in src.cells]
        assert any("parameters" in c.metadata.get("tags", []) for c in nb.cells), name


def test_a_case_whose_stage_writes_nothing_optional_is_up_to_date(tmp_path, monkeypatch):
    """A user case without a baseline visit writes no damage dataset (stage 06 has
    nothing to compare with): a passed run without it is complete; one that wrote
    it must keep it."""
    from trussnb.run.batch import why_rerun, write_stamp
    from trussnb.stages.table import optional_datasets

    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(tmp_path / "outputs"))
    assert optional_datasets("mybridge", "user") == ["damage"]
    everything = case_outputs("mybridge", "quick", "user")
    required = case_outputs("mybridge", "quick", "user", required=True)
    assert "damage.nc" in [f.name for f in everything]
    assert "damage.nc" not in [f.name for f in required]
    assert set(required) < set(everything)
    fp = {"fingerprint": "f", "parameters": "p", "code": "c", "reference case": ""}
    for f in required:
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("")
    write_stamp("mybridge", "quick", world="user", fingerprint="f", parts=fp, status="passed",
                outputs=[f.name for f in everything if f.exists()])
    assert why_rerun("mybridge", "quick", fp, "user") is None
    # a run that wrote it lists it: it is then an output like the others
    dmg = next(f for f in everything if f.name == "damage.nc")
    dmg.write_text("")
    write_stamp("mybridge", "quick", world="user", fingerprint="f", parts=fp, status="passed",
                outputs=[f.name for f in everything if f.exists()])
    dmg.unlink()
    assert why_rerun("mybridge", "quick", fp, "user") == "1 output(s) missing (damage.nc)"
    # a required output missing is a rerun whatever the stamp lists
    required[1].unlink()
    assert why_rerun("mybridge", "quick", fp, "user").startswith("2 output(s) missing")


@pytest.mark.slow
def test_an_interrupted_batch_says_so_in_one_line_and_keeps_what_it_had(tmp_path):
    """Ctrl-C (SIGINT to the batch's process group, as a terminal sends it) while a
    notebook runs: exit 130 with one line and no traceback; the running case is
    stamped "interrupted", the case that never started keeps its stamp, the previous
    executed notebook and its log are as they were, and no kernel is left running."""
    import json
    import signal
    import subprocess
    import sys
    import time

    import nbformat
    import psutil

    from trussnb.run.batch import partial_notebook

    params = _params_copy(tmp_path)
    outputs = tmp_path / "outputs"
    und, d01 = outputs / "quick" / "undamaged", outputs / "quick" / "damage01"
    und.mkdir(parents=True)
    d01.mkdir(parents=True)
    previous = und / "00_pbgm.undamaged.ipynb"
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("the previous run")])
    nbformat.write(nb, previous)
    (und / "00_pbgm.undamaged.log").write_text("the previous log\n")
    before = previous.read_bytes()
    (d01 / "batch.json").write_text('{"status": "passed", "fingerprint": "earlier"}')
    env = dict(os.environ, TRUSSNB_OUTPUTS=str(outputs), TRUSSNB_PARAMS=str(params))
    proc = subprocess.Popen([sys.executable, "-m", "trussnb", "batch", "--cases", "undamaged",
                             "damage01", "--jobs", "1", "--no-report"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            # as a terminal's foreground job: SIGINT not ignored (an earlier
                            # test's library may have set it ignored in this process, and an
                            # ignored signal is inherited)
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    running = partial_notebook(previous)[0]
    try:
        t0 = time.time()
        while not running.exists() and proc.poll() is None and time.time() - t0 < 120:
            time.sleep(0.2)
        assert running.exists(), "00_pbgm never started"
        time.sleep(2)                                     # the kernel is executing cells
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=180)   # a loaded machine ends kernels slowly
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    text = out + err
    assert proc.returncode == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    said = [ln for ln in text.splitlines() if "interrupted" in ln]
    assert said == ["interrupted: 0 case(s) done, 1 stopped (undamaged), the rest (1) not run; "
                    "run again to resume"], text
    assert previous.read_bytes() == before
    assert (und / "00_pbgm.undamaged.log").read_text() == "the previous log\n"
    assert not [f.name for f in und.iterdir() if ".partial." in f.name]
    assert json.loads((und / "batch.json").read_text())["status"] == "interrupted"
    assert (d01 / "batch.json").read_text() == '{"status": "passed", "fingerprint": "earlier"}'
    time.sleep(1)
    left = []
    for p in psutil.process_iter():
        with contextlib.suppress(psutil.Error):
            if p.environ().get("TRUSSNB_OUTPUTS") == str(outputs):
                left.append(p.cmdline()[:3])
    assert not left, left
    with _env(TRUSSNB_OUTPUTS=outputs, TRUSSNB_PARAMS=params):
        tasks, fp, _ = plan(["undamaged"], "quick")
        assert fp["undamaged"]["reason"] == "last run interrupted" and len(tasks) == len(NOTEBOOKS)


def test_a_failure_names_the_line_that_raised_not_the_cells_first():
    """IPython's traceback says which line of the cell raised ("Cell In[4], line 3"):
    the batch's summary names that line (the failing call), not the cell's import."""
    from trussnb.run.batch import failing_line

    src = "import pandas as pd\nfrom x import y\n\nds = track_case(params)\nprint(ds)"
    tb = ["\x1b[0;31m---------------------------------------------------------\x1b[0m",
          "\x1b[0;31mTrackingError\x1b[0m                             Traceback (most recent call last)",
          "Cell \x1b[0;32mIn[4], line 4\x1b[0m\n\x1b[1;32m----> 4\x1b[0m ds = track_case(params)",
          "File \x1b[0;32m/work/trussnb/stages/track.py:120\x1b[0m, in \x1b[0;36mtrack_case\x1b[0m"]
    assert failing_line(src, tb) == "line 4: ds = track_case(params)"
    assert failing_line(src, ["KeyError: 'x'"]) == "import pandas as pd"   # no cell frame

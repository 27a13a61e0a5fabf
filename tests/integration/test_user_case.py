"""A user's own case (issue 17, item 1): new-case, then the batch on it, with no truth.

The user's files are made from a quick field-world video as a user would have them:
the video, the clicks of the calibration nodes and the sensors with their nominal
coordinates, the clicked static points and the checkerboard video. The batch runs
with every opening of a truth file (``truth*.nc``, ``truth*.json``) made to fail in
every process it starts (an audit hook installed by ``sitecustomize``).
"""
import csv
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from trussnb.io.case import CaseError
from trussnb.io.params import load_params
from trussnb.synth.user_example import user_files_from_case

TRIPWIRE = textwrap.dedent('''
    import os, re, sys
    _truth = re.compile(r"^truth.*\\.(nc|json)$")
    def _hook(event, args):
        if event == "open" and args and isinstance(args[0], (str, bytes, os.PathLike)):
            name = os.path.basename(os.fsdecode(args[0]))
            if _truth.match(name):
                raise PermissionError(f"a user case opened a truth file: {args[0]}")
    sys.addaudithook(_hook)
''')


def _write_csv(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


@pytest.fixture(scope="module")
def user_files(tmp_path_factory):
    from trussnb.synth.pbgm import generate_case

    src = tmp_path_factory.mktemp("rendered")
    p = load_params("undamaged", "quick", world="field")
    rendered = generate_case(p, src / "undamaged", jobs=1, progress=False)
    files = user_files_from_case(src / "undamaged", tmp_path_factory.mktemp("user_files"))
    files["truth"] = rendered["truth"]
    return files


@pytest.fixture()
def outputs(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(tmp_path / "outputs"))
    return tmp_path / "outputs"


@pytest.mark.slow
def test_new_case_and_batch_open_no_truth(user_files, outputs, tmp_path, monkeypatch):
    from trussnb.stages.user_case import new_case
    from trussnb.run.batch import run_batch

    hook = tmp_path / "tripwire"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(TRIPWIRE)
    env_path = os.pathsep.join([str(hook), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    # the tripwire works: a process with it cannot open the rendered case's truth
    probe = subprocess.run([sys.executable, "-c", f"open({str(user_files['truth'])!r}, 'rb')"],
                           env={**os.environ, "PYTHONPATH": env_path}, capture_output=True,
                           text=True)
    assert probe.returncode != 0 and "opened a truth file" in probe.stderr

    from trussnb.model.structure_file import spec_structure_path

    folder = new_case("mybridge", user_files["video"], user_files["control"],
                      user_files["measurement"], fixed_points=user_files["fixed"],
                      lens_target=user_files["lens"], readout_s=0.006,
                      structure=spec_structure_path())
    assert (folder / "case.yaml").exists()
    monkeypatch.setenv("PYTHONPATH", env_path)
    summaries, rep, results = run_batch(["mybridge"], "quick", jobs=1,
                                        settings={"world.name": "user"}, progress=False,
                                        log=lambda *a: None)
    failed = [(r.notebook, r.error) for r in results if not r.ok]
    assert not failed and [s.status for s in summaries] == ["passed"]
    assert rep is not None and rep.ok and rep.notebook == "07_user_report", rep
    out = outputs / "user" / "quick" / "mybridge"
    assert not list(out.glob("truth*")) and not list(out.glob("table*"))
    with open(out / "modes.csv", newline="") as fh:
        modes = list(csv.DictReader(fh))
    f1 = float(modes[0]["frequency_efdd_hz"])
    # the field world's first vertical mode (its OpenSeesPy model), within one line of the
    # 2-s record (fs / 128 = 0.94 Hz): the user path found the structure's mode
    code = ("import trussnb.synth.opensees_truth as ot; m = ot.build_field_model(); "
            "d = ot.field_modes(m, 12); print(float(d.frequency[d.vertical_order == 1][0]))")
    exact = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                 check=True).stdout.split()[-1])
    assert abs(f1 - exact) < 120.0 / 128, (f1, exact)
    # paired with the nominal FE model of the structure file: the first vertical bending
    # mode's vertical shape at the sensors (the pipeline's model, not the field world's)
    from trussnb.io import conventions as cv

    m = cv.open_dataset(out / "modal_id.nc").isel(record=-1)
    assert float(m.mac_prior.values[0]) > 0.9 and abs(float(m.fe_frequency.values[0]) - exact) < 0.5
    import pyuff

    uff = pyuff.UFF(str(out / "modes.uff"))
    types = list(uff.get_set_types())
    assert types[0] == 15 and types.count(55) == len(modes) and types.count(58) == 16
    assert abs(uff.read_sets(1)["freq"] - f1) < 1e-3
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["user_case"] == "mybridge" and "truth" not in manifest["files"]
    # no reference sensors: Eq. 10 cannot run, and the modes' record says so
    assert not (out / "geometry_optimisation.nc").exists()
    assert m.attrs["conversion"] == "OPTME_INV" and "no reference sensors" in m.attrs[
        "conversion_note"]
    # the twin of the structure file (Eq. 13) on the modes paired with its FE modes
    tw = cv.open_dataset(out / "twin.nc")
    assert 1 <= tw.sizes["mode"] <= len(modes) and float(tw.tuned_mac.min()) >= 0.8
    # the grid holds the nominal factors (1, 1, 1): the optimum is no worse than the untuned
    fe_, f0 = tw.experiment_frequency.values, tw.initial_frequency.values
    J0 = float(np.sum(((f0 - fe_) / fe_) ** 2) + np.sum(1 - tw.initial_mac.values))
    assert tw.attrs["J_optimum"] <= J0 + 1e-12

    # --- with the site's contact sensors, and a later visit of the same bridge ----------
    new_case("withsensors", user_files["video"], user_files["control"],
             user_files["measurement"], fixed_points=user_files["fixed"],
             lens_target=user_files["lens"], readout_s=0.006,
             structure=spec_structure_path(), reference_sensors=user_files["sensors"])
    # the same video filmed again, no sensors: it reuses the first visit's optimum and twin
    new_case("visit2", user_files["video"], user_files["control"], user_files["measurement"],
             fixed_points=user_files["fixed"], lens_target=user_files["lens"],
             readout_s=0.006, structure=spec_structure_path(), baseline="withsensors")
    summaries, rep, results = run_batch(["visit2", "withsensors"], "quick", jobs=1,
                                        settings={"world.name": "user"}, progress=False,
                                        log=lambda *a: None)
    failed = [(r.notebook, r.error) for r in results if not r.ok]
    assert not failed and rep is not None and rep.ok, (failed, rep)
    ws = outputs / "user" / "quick" / "withsensors"
    g = cv.open_dataset(ws / "geometry_optimisation.nc")
    assert float(g.error_optimised) <= float(g.error_initial)
    # Eq. 11's bars: the SPEC truss's two bottom cross members, found from the points
    from trussnb.model.structure import DEPTH_BARS

    assert sorted(map(tuple, g.depth_bars.values.tolist())) == sorted(DEPTH_BARS)
    # the LVDTs' 12 ms offset (params/worlds/field.yaml), found to a fraction of a frame
    assert abs(g.attrs["reference_clock_offset_s"] - 0.012) < 0.004
    mw = cv.open_dataset(ws / "modal_id.nc")
    assert mw.attrs["conversion"] == "proposed" and "sensors" in mw.attrs["conversion_note"]
    v2 = outputs / "user" / "quick" / "visit2"
    mv = cv.open_dataset(v2 / "modal_id.nc")
    assert mv.attrs["conversion"] == "proposed" and "'withsensors'" in mv.attrs[
        "conversion_note"]
    tv = cv.open_dataset(v2 / "twin.nc")
    # the same record twice: every mode matched with MAC 1 and no change
    assert tv.attrs["baseline"] == "withsensors" and float(tv.mac_baseline.min()) > 0.9999
    np.testing.assert_allclose(tv.frequency_change.values, 0.0, atol=1e-9)
    np.testing.assert_allclose(tv.tuned_frequency.values, cv.open_dataset(
        ws / "twin.nc").tuned_frequency.values)
    # the same record is no damage: p = 1 and nothing to localise
    dv = cv.open_dataset(v2 / "damage.nc")
    assert dv.attrs["detected"] == 0 and dv.attrs["p_value"] > 0.5
    assert dv.attrs["localisable"] == 0
    np.testing.assert_allclose(dv.frequency_change.values, 0.0, atol=1e-12)
    # each mode's uncertainty is in the modes' record: a standard error wherever at
    # least 5 of the bootstrap records found the mode, NaN (not a number made up) where not
    B = mv.sizes["boot"]
    found = mv.n_missed.values[-1] <= B - 5
    se = mv.frequency_se.values[-1]
    assert found[0] and np.all(se[found] > 0) and np.all(np.isnan(se[~found]))


def _new(files, name="bridge2", **kw):
    from trussnb.stages.user_case import new_case
    from trussnb.model.structure_file import spec_structure_path

    return new_case(name, files.get("video"), files["control"], files["measurement"],
                    structure=spec_structure_path(), **kw)


def _edit(src, dst, fn):
    with open(src, newline="") as fh:
        rows = list(csv.DictReader(fh))
    rows = fn(rows)
    _write_csv(dst, list(rows[0]), [list(r.values()) for r in rows])
    return dst


@pytest.mark.parametrize("what, fn, match", [
    ("control", lambda r: r[:5], "5 control points; at least 6"),
    ("control", lambda r: [{**{k: v for k, v in x.items() if k != "node"}, "Y": "0.0"}
                           for x in r], "lie on one plane"),
    ("control", lambda r: [{**r[0], "u": "5000"}] + r[1:], "outside the"),
    ("measurement", lambda r: r[:2], "at least 3"),
    ("measurement", lambda r: [{**r[0], "u": str(float(r[0]["u"]) + 3)}] + r[1:],
     "different pixels or coordinates"),
    ("control", lambda r: r + [{**r[-1], "label": "twin"}], "same point"),
])
@pytest.mark.slow
def test_bad_user_inputs_are_named_and_nothing_is_written(user_files, outputs, tmp_path, what,
                                                          fn, match):
    files = dict(user_files)
    files[what] = _edit(user_files[what], tmp_path / f"{what}.csv", fn)
    with pytest.raises(CaseError, match=match):
        _new(files)
    assert not (outputs / "user" / "cases" / "bridge2").exists()


@pytest.mark.slow
def test_points_by_structure_node(user_files, outputs, tmp_path):
    """A node column names the structure's nodes (their X, Y, Z); a node it does not
    have, or a node column without a structure, is named."""
    from trussnb.stages.user_case import check_user_inputs
    from trussnb.model.structure_file import spec_structure_path

    st = spec_structure_path()
    nodes_only = _edit(user_files["measurement"], tmp_path / "m.csv",
                       lambda r: [{k: x[k] for k in ("label", "u", "v", "node")} for x in r])
    info = check_user_inputs(user_files["video"], user_files["control"], nodes_only,
                             structure=st)
    with open(user_files["measurement"], newline="") as fh:
        given = np.array([[float(r[c]) for c in "XYZ"] for r in csv.DictReader(fh)])
    np.testing.assert_allclose(info["measurement"].xyz, given, atol=1e-5)
    bad = _edit(nodes_only, tmp_path / "bad.csv", lambda r: [{**r[0], "node": "999"}] + r[1:])
    with pytest.raises(CaseError, match=r"S1 \(node 999\)"):
        check_user_inputs(user_files["video"], user_files["control"], bad, structure=st)
    with pytest.raises(CaseError, match="needs the structure file"):
        check_user_inputs(user_files["video"], user_files["control"], nodes_only)


@pytest.mark.slow
def test_case_names_and_replacing(user_files, outputs):
    with pytest.raises(CaseError, match="is taken"):
        _new(user_files, name="undamaged")
    with pytest.raises(CaseError, match="letter first"):
        _new(user_files, name="my bridge")
    _new(user_files)
    with pytest.raises(CaseError, match="exists"):
        _new(user_files)
    _new(user_files, force=True)
    p = load_params("bridge2", "quick")
    assert p.world == "user" and p["modal.conversion"] == "proposed"
    from trussnb.io.params import ParamsError

    with pytest.raises(ParamsError, match="'user' world"):
        load_params("bridge2", "quick", world="field")
    with pytest.raises(ParamsError, match="user cases"):
        load_params("undamaged", "quick", world="user")


@pytest.mark.slow
def test_remaking_a_case_leaves_no_old_input_behind(user_files, outputs, tmp_path):
    """A case remade without its static points, lens target or structure: stage 00 of
    the next run removes the earlier run's copies (stage 03 and 01 would use them)."""
    from trussnb.io.paths import case_dir
    from trussnb.stages.user_case import import_case

    _new(user_files, name="yes", fixed_points=user_files["fixed"],
         lens_target=user_files["lens"])              # 'yes' is a YAML boolean, unquoted
    p = load_params("yes", "quick")
    assert p["case.name"] == "yes"
    folder = case_dir("yes", "quick", "user")
    import_case(p, folder)
    assert (folder / "fixed_points.csv").exists() and (folder / "lens_target.avi").exists()
    from trussnb.stages.user_case import new_case

    def no_node(r):
        return [{k: v for k, v in x.items() if k != "node"} for x in r]
    plain = _edit(user_files["measurement"], tmp_path / "plain.csv", no_node)
    plain_c = _edit(user_files["control"], tmp_path / "plain_c.csv", no_node)
    new_case("yes", user_files["video"], plain_c, plain, force=True)
    import_case(load_params("yes", "quick"), folder)
    assert not (folder / "fixed_points.csv").exists()
    assert not (folder / "lens_target.avi").exists() and not (folder / "structure.yaml").exists()


def test_a_header_with_spaces_reads(tmp_path):
    from trussnb.io.case import read_points

    f = tmp_path / "p.csv"
    f.write_text("label, u, v, X, Y, Z\nA, 1, 2, 0.1, 0.2, 0.3\n")
    t = read_points(f, require=("label", "u", "v", "X", "Y", "Z"))
    assert t.labels == ["A"] and t.uv.tolist() == [[1.0, 2.0]]


@pytest.mark.slow
def test_roi_rectangles_are_checked_and_kept(user_files, outputs, tmp_path):
    """rois.csv (the picking widget's ROI mode): each rectangle must hold exactly one
    measurement point; a good one is copied with the case and put where stage 03
    reads it."""
    from trussnb.io.case import point_rois, read_points

    m = read_points(user_files["measurement"])
    (u1, v1), (u2, v2) = m.uv[0], m.uv[1]
    good = tmp_path / "rois.csv"
    _write_csv(good, ["label", "u", "v", "width", "height"], [["R1", u1, v1 + 3, 24, 16]])
    folder = _new(user_files, name="withrois", rois=good)
    got = point_rois(folder / "rois.csv", m.labels, m.uv)
    assert list(got) == [m.labels[0]]
    np.testing.assert_allclose(got[m.labels[0]], (u1 - 12, v1 + 3 - 8, u1 + 12, v1 + 3 + 8))
    from trussnb.io.case import case_file
    from trussnb.io.paths import case_dir
    from trussnb.stages.user_case import import_case

    results = case_dir("withrois", "quick", "user")
    import_case(load_params("withrois", "quick"), results)
    assert case_file(results, "rois").read_text() == good.read_text()
    both = tmp_path / "both.csv"                      # wide enough for two neighbours
    _write_csv(both, ["label", "u", "v", "width", "height"],
               [["R1", (u1 + u2) / 2, (v1 + v2) / 2, abs(u2 - u1) + 10, 20]])
    with pytest.raises(CaseError, match="holds 2 measurement points"):
        _new(user_files, name="bad1", rois=both)
    empty = tmp_path / "empty.csv"
    _write_csv(empty, ["label", "u", "v", "width", "height"], [["R1", 5, 5, 6, 6]])
    with pytest.raises(CaseError, match="holds 0 measurement points"):
        _new(user_files, name="bad2", rois=empty)
    tiny = tmp_path / "tiny.csv"
    _write_csv(tiny, ["label", "u", "v", "width", "height"], [["R1", u1, v1, 3, 20]])
    with pytest.raises(CaseError, match="at least 5×5"):
        _new(user_files, name="bad3", rois=tiny)
    from trussnb.stages.user_case import user_input_dir

    assert not user_input_dir("bad1").exists() and not user_input_dir("bad3").exists()

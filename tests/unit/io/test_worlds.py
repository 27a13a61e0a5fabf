"""The two worlds and the seed split (issue 15): which seeds a run draws, where it writes,
and the contact-sensor reference put on the video's clock."""
import numpy as np
import pytest
import xarray as xr

from trussnb.evaluate import report
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import CASES, load_params
from trussnb.io.paths import PARAMS_DIR, case_dir
from trussnb.method.conversion import resample_reference
from trussnb.model.structure import node_number


def test_report_and_tune_seeds_never_meet_in_any_case_or_world():
    report_seeds, tune_seeds = set(), set()
    for world in ("paper", "field"):
        for c in CASES:
            report_seeds.add(load_params(c, "quick", world=world, overrides={
                "seeds.role": "report"}).seed)
            for rep in (0, 1, 99):
                tune_seeds.add(load_params(c, "quick", world=world, overrides={
                    "seeds.role": "tune", "seeds.replicate": rep}).seed)
    assert len(report_seeds) == 2 * len(CASES)
    assert len(tune_seeds) == 2 * len(CASES) * 3
    assert not report_seeds & tune_seeds
    # the default run is a report run (the project's params; this suite itself runs on a
    # tune copy, see conftest.py); the paper world's tune seeds are the seeds every choice
    # before the split looked at (the case files' own)
    p = load_params("damage03", "quick", params_dir=PARAMS_DIR)
    assert p["seeds.role"] == "report" and p.seed != p["case.seed"]
    assert load_params("damage03", "quick", params_dir=PARAMS_DIR,
                       overrides={"seeds.role": "tune"}).seed == 1003
    assert load_params("damage03", "quick").seed == 1003          # the suite: tune seeds


def test_the_field_world_has_its_own_truth_reference_and_folder():
    paper, field = load_params("damage07", "quick"), load_params("damage07", "quick",
                                                                world="field")
    assert (paper["truth.engine"], field["truth.engine"]) == ("modal", "opensees")
    assert (paper["reference.kind"], field["reference.kind"]) == ("exact", "lvdt")
    for key in ("camera.yaw_deg", "camera.distance_m", "damage.member", "damage.reduction"):
        assert paper[key] == field[key]                  # same case, same camera pose
    assert case_dir("damage07", "quick", "field").parts[-3:] == ("field", "quick", "damage07")
    assert case_dir("damage07", "quick") != case_dir("damage07", "quick", "field")


def test_the_report_says_which_seeds_its_numbers_come_from(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(tmp_path))
    for c, role in (("undamaged", "report"), ("damage01", "report")):
        p = load_params(c, "quick", overrides={"seeds.role": role})
        ds = xr.Dataset({"error_std": (("method",), [1e-4], cv.attrs("m", "error"))},
                        coords={"method": ("method", ["proposed"], cv.attrs("1", "method"))})
        cv.write_dataset(ds, case_file(case_dir(c, "quick"), "table3"), settings=p.to_dict())
    note = report.seed_note("quick", ["undamaged", "damage01"])
    seeds = sorted(load_params(c, "quick", overrides={"seeds.role": "report"}).seed
                   for c in ("undamaged", "damage01"))
    assert note.startswith("seeds shown: report") and f"{seeds[0]}-{seeds[1]}" in note
    assert "never on these" in note
    p = load_params("damage01", "quick", overrides={"seeds.role": "tune"})
    cv.write_dataset(ds, case_file(case_dir("damage01", "quick"), "table3"),
                     settings=p.to_dict())
    mixed = report.seed_note("quick", ["undamaged", "damage01"])
    assert "mixed" in mixed and "damage01: tune" in mixed and "never on these" not in mixed
    # a tune run says so, and never claims its numbers are free of choices
    tune = report.seed_note("quick", ["damage01"])
    assert tune.startswith(f"seeds shown: tune {p.seed}") and "not for reporting" in tune
    assert "never on these" not in tune
    # Table 3 of both worlds: the seeds column from the stored datasets, not the params
    # files (which here say tune for both, while undamaged ran on a report seed)
    assert report._seed_range("quick", ["undamaged"], "paper") == f"report {seeds[0]}"


def test_a_contact_sensor_record_is_put_on_the_video_clock():
    fs_s, fs_v = 500.0, 120.0
    t_s = np.arange(0, 4.0, 1 / fs_s)
    f = np.array([3.0, 8.0, 27.0])
    x = np.sin(2 * np.pi * f[:, None] * t_s).sum(0) * 1e-3
    t_v = np.arange(0, 3.9, 1 / fs_v)
    y = resample_reference(t_s, x, t_v, fs_v)
    truth = np.sin(2 * np.pi * f[:, None] * t_v).sum(0) * 1e-3
    mid = (t_v > 0.5) & (t_v < 3.4)                       # away from the filter's ends
    # linear interpolation of a 27 Hz sine at 500 Hz: error <= (pi f / fs)^2 / 2 of 1 mm
    assert np.abs(y - truth)[mid].max() < 1e-3 * (np.pi * 27 / fs_s) ** 2 / 2 * 3 + 2e-6
    # content above the video's Nyquist is removed before sampling (no aliasing)
    y_hi = resample_reference(t_s, 1e-3 * np.sin(2 * np.pi * 100.0 * t_s), t_v, fs_v)
    assert np.abs(y_hi[mid]).max() < 2e-5
    with pytest.raises(ValueError, match="increasing"):
        resample_reference(t_s[::-1], x, t_v, fs_v)


def test_stage_04_reads_three_lvdts_on_their_own_clock(tmp_path):
    """The field world's reference (three vertical LVDTs, 500 Hz, own clock) becomes the
    video's (time, node, 3) with z at the three sensor nodes and NaN elsewhere."""
    from trussnb.stages.convert import reference_record
    from trussnb.synth.sensors import SensorLayout, record_reference
    from trussnb.model.structure import SENSOR_NODES

    fs = 960.0
    t = np.arange(0, 3.0, 1 / fs)
    nodes = np.array([node_number("bottom", "near", s) for s in (4, 7, 10)])
    truth = np.zeros((len(t), 3, 3))
    for k in range(3):
        truth[:, k, 2] = 1e-3 * (k + 1) * np.sin(2 * np.pi * 6.0 * t)
    layout = SensorLayout(kind="lvdt", nodes=tuple(int(n) for n in nodes), noise=0.0,
                          clock_offset_s=0.0, clock_drift_ppm=0.0)
    ds = record_reference(t, truth, nodes, layout, seed=1)
    folder = tmp_path / "undamaged"
    cv.write_dataset(ds, case_file(folder, "reference_displacement"))
    t_video = np.arange(0, 2.5, 1 / 120.0)
    ref = reference_record(folder, np.array(SENSOR_NODES), t_video)
    assert ref.shape == (len(t_video), 16, 3)
    have = np.isfinite(ref).any(0)
    assert have.sum() == 3 and have[:, 2].sum() == 3           # z at three sensors only
    j = list(SENSOR_NODES).index(int(nodes[1]))
    want = 2e-3 * np.sin(2 * np.pi * 6.0 * t_video)
    mid = (t_video > 0.3) & (t_video < 2.2)
    # the LVDT's own anti-alias filter delays 6 Hz by a fraction of a millisecond
    assert np.abs(ref[mid, j, 2] - want[mid]).max() < 2e-3 * 2 * np.pi * 6.0 * 2e-3

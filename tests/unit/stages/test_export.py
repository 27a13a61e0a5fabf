"""The modes out to other tools (trussnb.stages.export): a known mode set and known time
histories written as CSV and universal file, and read back (the CSV as text, the UFF by
pyuff, an independent reader) to the written numbers."""
import csv

import numpy as np
import pytest
import xarray as xr

from trussnb.stages.export import MODES_CSV, MODES_UFF, export_modes, write_uff

POINTS = ["S1", "S2", "S3"]
FREQ_FDD = np.array([[8.25, 27.0], [8.30, 27.5]])          # (record, mode) [Hz]
FREQ_EFDD = np.array([[8.27, 27.23], [8.31, 27.41]])
DAMPING = np.array([[0.0176, 0.0137], [0.018, 0.012]])
SHAPES = np.array([[[0.5, 0.7071, 0.5], [0.7071, 0.0, -0.7071]],
                   [[0.49, 0.72, 0.49], [0.70, np.nan, -0.71]]])   # (record, mode, point)
FS = 120.0
T = np.arange(240) / FS
XYZ = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.4, 0.4]])


def _modal():
    return xr.Dataset(
        {"frequency_fdd": (("record", "mode"), FREQ_FDD),
         "frequency_efdd": (("record", "mode"), FREQ_EFDD),
         "damping_efdd": (("record", "mode"), DAMPING),
         "shape": (("record", "mode", "point"), SHAPES)},
        coords={"record": ["first", "whole"], "mode": [1, 2], "point": POINTS},
        attrs={"conversion": "proposed"})


def _z(k):
    """Point k's vertical displacement [m] in the 'proposed' conversion."""
    return 1e-3 * (k + 1) * np.sin(2 * np.pi * 8.27 * T + k)


def _displacement():
    d = np.zeros((2, len(T), len(POINTS), 3))
    for k in range(len(POINTS)):
        d[1, :, k, 2] = _z(k)
        d[0, :, k, 2] = -9.0                     # another conversion: must not be written
    return xr.Dataset({"displacement": (("conversion", "time", "point", "component"), d)},
                      coords={"conversion": ["OPTME_INV", "proposed"], "time": T,
                              "point": POINTS, "component": ["x", "y", "z"]})


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export")
    return export_modes(_modal(), _displacement(), folder, xyz=XYZ)


def test_the_csv_has_a_row_per_record_and_mode_with_the_numbers(written):
    assert written["csv"].name == MODES_CSV
    with open(written["csv"], newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["record", "mode", "frequency_fdd_hz", "frequency_efdd_hz",
                             "damping", *POINTS]
    assert [(r["record"], int(r["mode"])) for r in rows] == [
        ("first", 1), ("first", 2), ("whole", 1), ("whole", 2)]
    for row, (i, j) in zip(rows, [(0, 0), (0, 1), (1, 0), (1, 1)]):
        assert float(row["frequency_fdd_hz"]) == FREQ_FDD[i, j]
        assert float(row["frequency_efdd_hz"]) == FREQ_EFDD[i, j]
        assert float(row["damping"]) == DAMPING[i, j]
        np.testing.assert_allclose([float(row[p]) for p in POINTS], SHAPES[i, j], atol=5e-7)


def test_the_universal_file_holds_the_points_the_last_records_modes_and_the_records(written):
    import pyuff

    assert written["uff"].name == MODES_UFF
    uff = pyuff.UFF(str(written["uff"]))
    assert list(uff.get_set_types()) == [15, 55, 55, 58, 58, 58]
    sets = uff.read_sets()
    geo = sets[0]
    np.testing.assert_array_equal(geo["node_nums"], [1, 2, 3])
    np.testing.assert_allclose(np.c_[geo["x"], geo["y"], geo["z"]], XYZ)
    for j, s in enumerate(sets[1:3]):                      # the 'whole' record's modes
        assert s["mode_n"] == j + 1
        assert s["freq"] == pytest.approx(FREQ_EFDD[1, j], abs=1e-6)
        assert s["modal_damp_vis"] == pytest.approx(DAMPING[1, j], abs=1e-6)
        np.testing.assert_array_equal(s["node_nums"], [1, 2, 3])
        np.testing.assert_allclose(s["r3"], np.nan_to_num(SHAPES[1, j]), atol=1e-6)  # NaN: 0
        np.testing.assert_allclose(s["r1"], 0) and np.testing.assert_allclose(s["r2"], 0)
    for k, s in enumerate(sets[3:]):
        assert s["rsp_node"] == k + 1 and s["rsp_dir"] == 3
        np.testing.assert_allclose(s["x"], T, rtol=1e-6)   # the header's 6-digit step
        np.testing.assert_allclose(s["data"], _z(k), rtol=1e-6, atol=1e-12)


def test_write_uff_replaces_the_file_and_defaults_the_coordinates(tmp_path):
    import pyuff

    path = tmp_path / "one.uff"
    path.write_text("stale\n")
    one = _modal().isel(record=0)
    assert write_uff(one, _displacement(), path) == path
    sets = pyuff.UFF(str(path)).read_sets()
    assert len(sets) == 1 + 2 + 3
    np.testing.assert_array_equal(np.c_[sets[0]["x"], sets[0]["y"], sets[0]["z"]], 0)
    assert sets[1]["freq"] == pytest.approx(FREQ_EFDD[0, 0], abs=1e-6)

"""A tracking's netCDF as modal records: the measured axes only, gaps filled, the
frequency of a known motion found (the README's "A real recording")."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.stages.user_case import identify_records, records_of_tracking


def _tracking(path, n=600, fs=150.0):
    """Three points vibrating at 12.5 and 31 Hz in v; P2 an edge (u undetermined, NaN);
    frame 100 skipped (NaN everywhere); P3's u measured in a third of the frames."""
    t = np.arange(n) / fs
    rng = np.random.default_rng(0)
    q1, q2 = np.sin(2 * np.pi * 12.5 * t), 0.5 * np.sin(2 * np.pi * 31.0 * t + 0.3)
    d = np.zeros((n, 3, 2))
    for k, (a, b) in enumerate([(1.0, 0.8), (0.7, -0.6), (0.4, 1.0)]):
        d[:, k, 1] = a * q1 + b * q2 + 0.01 * rng.standard_normal(n)
        d[:, k, 0] = 0.3 * q1 + 0.01 * rng.standard_normal(n)
    d[:, 1, 0] = np.nan                       # the edge's undetermined axis
    d[100] = np.nan                           # a skipped frame
    d[::3, 2, 0] = np.nan
    d[1::3, 2, 0] = np.nan                    # P3's u: a third of the frames
    ds = xr.Dataset({"displacement_px": (("time", "point", "axis"), d, cv.attrs("px", "d")),
                     "determined": (("point", "axis"), [[True, True], [False, True],
                                                        [True, True]], cv.attrs("1", "ok"))},
                    coords={"time": ("time", t, cv.attrs("s", "t")),
                            "point": ("point", ["P1", "P2", "P3"], cv.attrs("1", "p")),
                            "axis": ("axis", ["u", "v"], cv.attrs("1", "a"))})
    cv.write_dataset(ds, path)
    return path


def test_a_tracking_becomes_records_of_its_measured_axes(tmp_path):
    path = _tracking(tmp_path / "t.nc")
    with pytest.warns(UserWarning) as w:
        rec = records_of_tracking(path)
    msgs = " ".join(str(x.message) for x in w)
    assert "left out: P3_u (33 %)" in msgs
    assert "4 samples of 4 channels were not measured" in msgs   # frame 100, 4 channels
    assert rec.channels == ["P1_u", "P1_v", "P2_v", "P3_v"]
    assert np.isfinite(rec.data).all() and rec.time[1] == pytest.approx(1 / 150)
    ds = cv.open_dataset(path)
    mid = 0.5 * (ds.displacement_px.values[99, 0, 1] + ds.displacement_px.values[101, 0, 1])
    assert rec.data[100, 1] == pytest.approx(mid)            # linear across the gap


def test_identify_finds_the_known_frequencies_of_a_tracking(tmp_path):
    path = _tracking(tmp_path / "t.nc")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        modal, _ = identify_records(path, write=False)
    f = modal.frequency_fdd.values[0]
    df = modal.attrs["fs"] / modal.attrs["nperseg"]
    for want in (12.5, 31.0):
        assert np.min(np.abs(f - want)) <= df, (f, want)

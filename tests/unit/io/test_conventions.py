"""Dataset writer/reader: attributes enforced, settings kept, atomic writes."""
import numpy as np
import pytest
import xarray as xr

from trussnb.io.conventions import attrs, open_dataset, settings_of, write_dataset


def _ds(n=5):
    return xr.Dataset({"d": ("time", np.arange(n, dtype=float), attrs("m", "displacement")),
                       "ok": ("time", np.arange(n) % 2 == 0, attrs("1", "flag"))},
                      coords={"time": ("time", np.arange(n) / 120, attrs("s", "time"))})


def test_roundtrip_with_settings(tmp_path):
    p = write_dataset(_ds(), tmp_path / "a" / "x.nc", settings={"gain": 2.5, "flag": True,
                                                                 "arr": np.arange(3)})
    back = open_dataset(p)
    np.testing.assert_array_equal(back.d.values, np.arange(5.0))
    assert back.d.attrs["units"] == "m"
    assert settings_of(back) == {"gain": 2.5, "flag": True, "arr": [0, 1, 2]}
    assert list(back.ok.values) == [1, 0, 1, 0, 1]


def test_refuses_variables_without_units(tmp_path):
    ds = _ds()
    ds["bad"] = ("time", np.zeros(5))
    with pytest.raises(ValueError, match="bad"):
        write_dataset(ds, tmp_path / "x.nc")
    assert not (tmp_path / "x.nc").exists()


def test_failed_write_leaves_old_file_and_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "x.nc"
    write_dataset(_ds(5), target)

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    with pytest.raises(RuntimeError):
        write_dataset(_ds(7), target)
    assert open_dataset(target).sizes["time"] == 5
    assert [p.name for p in tmp_path.iterdir()] == ["x.nc"]


def test_missing_file_is_clear(tmp_path):
    with pytest.raises(FileNotFoundError, match="no dataset"):
        open_dataset(tmp_path / "nope.nc")

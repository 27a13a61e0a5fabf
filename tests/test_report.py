"""The report's gathering of saved datasets along ``case`` (notebook 07)."""
import numpy as np
import pytest
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.evaluate import paper
from trussnb.evaluate import report
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.stages.convert import CONVERSIONS, expansion_modes


def _write_table3(case, errors):
    ds = xr.Dataset(
        {"error_std": ("conversion", np.asarray(errors) * 1e-4, cv.attrs("m", "error std"))},
        coords={"conversion": ("conversion", list(CONVERSIONS), cv.attrs("1", "method"))})
    cv.write_dataset(ds, case_dir(case, "quick") / "table3.nc")


def test_table3_gathers_cases_with_their_damage_and_the_papers_numbers(tmp_outputs):
    _write_table3("undamaged", [1, 2, 3, 4, 5, 6, 7])
    _write_table3("damage04", [3, 2, 1, 0, 1, 2, 3])
    _write_table3("damage07", [2, 2, 2, 2, 2, 2, 2])
    t3 = report.table3("quick")
    assert list(t3.case.values) == ["undamaged", "damage04", "damage07"]
    # Table 1: damage 4 at member 16, E reduced by 0.725; damage 7 at member 5 by 0.67
    assert list(t3.damage_member.values) == [0, 16, 5]
    np.testing.assert_allclose(t3.damage_reduction.values, [0.0, 0.725, 0.67])
    t = report.table3_table("quick")
    assert list(t.index) == ["undamaged", "damage04", "damage07", "mean"]
    np.testing.assert_allclose(t[("proposed", "ours")].values, [6, 2, 2, 10 / 3])
    np.testing.assert_allclose(t[("OPTME/MX", "ours")].values, [7, 3, 2, 4])
    # the paper prints Table 3 for undamaged and damage 1-5 only: damage07 has no row
    assert t.loc["undamaged", ("OPTME/INV", "paper")] == 4.75
    assert t.loc["damage04", ("HA/TR", "paper")] == 3.92
    assert np.isnan(t.loc["damage07", ("HA/TR", "paper")])
    assert np.isnan(t.loc["undamaged", ("OPTME/MX", "paper")])  # not a paper method
    assert t.loc["mean", ("proposed", "paper")] == pytest.approx((1.09 + 1.53) / 2)


def test_the_papers_table3_as_transcribed():
    # the paper's proposed column (Table 3), the six printed cases
    mean = np.mean([paper.TABLE3[c][-1] for c in paper.TABLE3])
    assert mean == pytest.approx((1.09 + 1.16 + 1.27 + 1.48 + 1.53 + 1.76) / 6)
    # its claim: about 70 % below un-optimised INV in the undamaged case (Table 2)
    assert 1 - paper.TABLE2["optimised"]["error std [m]"] / paper.TABLE2["initial"][
        "error std [m]"] == pytest.approx(0.770, abs=1e-3)


def test_combine_says_what_is_missing(tmp_outputs):
    with pytest.raises(FileNotFoundError, match="no case of profile 'quick' has table4"):
        report.table4("quick")


def test_expansion_modes_default_is_the_modes_below_nyquist():
    k = load_params("undamaged", "quick")["conversion.expansion_modes"]
    assert k == 0
    # nominal model: a lateral-torsional mode at 6.55 Hz and V1 at 8.02 Hz lie below 8.1 Hz
    assert expansion_modes(k, 16.2) == 2
    assert expansion_modes(k, 2 * 6.0) == 1
    assert expansion_modes(7, 120.0) == 7


def test_an_empty_case_list_means_no_case(tmp_outputs):
    _write_table3("undamaged", np.arange(7.0))
    assert report.available_cases("quick", "table3") == ["undamaged"]
    assert report.available_cases("quick", "table3", []) == []

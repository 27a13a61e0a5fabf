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


def test_the_papers_unprinted_cells_show_a_dash_and_ours_stay_numbers(tmp_outputs):
    _write_table3("undamaged", [1, 2, 3, 4, 5, 6, 7])
    _write_table3("damage07", [2, 2, 2, 2, 2, 2, 2])
    shown = report.for_display(report.table3_table("quick"))
    assert shown.loc["damage07", ("HA/TR", "paper")] == "—"       # the paper prints no row
    assert shown.loc["undamaged", ("OPTME/MX", "paper")] == "—"   # not a paper method
    assert shown.loc["undamaged", ("OPTME/INV", "paper")] == 4.75
    assert shown[("proposed", "ours")].dtype.kind == "f"           # ours untouched


def _damage(members, indices, interval=(0.3, 0.5)):
    n = len(members)
    return xr.Dataset(
        {"candidate_objective": ("rank", np.arange(1.0, n + 1) * 10),
         "candidate_member": ("rank", np.asarray(members)),
         "candidate_index": ("rank", np.asarray(indices)),
         "candidate_group": ("rank", [str(m) for m in members]),
         "profile": ("reduction", np.linspace(50, 1, 20)),
         },
        coords={"rank": np.arange(1, n + 1), "reduction": np.linspace(0, 0.95, 20)},
        attrs={"level": 0.9, "reduction_interval": list(interval)})


def test_the_localisation_figure_marks_the_truth_only_when_it_is_among_the_bars():
    from trussnb import plots
    from trussnb.evaluate.damage import true_rank

    d = _damage([28, 4, 9], [16, 5, 0])
    fig = plots.plot_localisation(d, true_member=4)
    a1, a2 = fig.axes[:2]
    assert "marked" in a1.get_title()
    assert [t.get_text() for t in a1.get_xticklabels()] == ["16", "5", "FE 9"]
    assert any("interval 0.30–0.50" in t.get_text() for t in a2.get_legend().get_texts())
    fig = plots.plot_localisation(d, true_member=77)
    assert "not among these 3" in fig.axes[0].get_title()
    assert true_rank(d, 4) == 2 and true_rank(d, 77) is None
    fig = plots.plot_localisation(_damage([28], [16], (np.nan, np.nan)), true_member=28)
    assert "no interval" in fig.axes[1].get_title()


def test_a_sensor_without_a_measurement_raises_no_empty_slice_warning():
    import warnings

    from trussnb import plots
    from trussnb.method.conversion import _demean

    a = np.c_[np.arange(5.0), np.full(5, np.nan)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)     # numpy's "Mean of empty slice"
        d = _demean(a)
        plots.plot_node_errors(np.array([[1e-4, 2e-4], [np.nan, np.nan]]),
                               np.array([[1e-4, 1e-4], [np.nan, np.nan]]), ["S1", "S2"])
    np.testing.assert_allclose(d[:, 0], np.arange(5.0) - 2)
    assert np.isnan(d[:, 1]).all()

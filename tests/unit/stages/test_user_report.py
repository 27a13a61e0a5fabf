"""The user cases' report tables (trussnb.stages.user_report) on case folders written here:
a baseline visit with a structure file's pairing and an Eq. 10 fit, a later visit
against it, and a case with no results yet. Every number shown is the saved one (in the
table's unit); nothing is recomputed."""
import numpy as np
import pytest
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import user_cases_dir
from trussnb.io.paths import case_dir
from trussnb.stages import user_report as ur

PROFILE = "quick"
a = cv.attrs


def _modal(folder, f_efdd, *, paired, note):
    n = len(f_efdd)
    f = np.array([np.asarray(f_efdd) * 1.01, f_efdd])            # records: first, whole
    v = {"frequency_fdd": (("record", "mode"), f + 0.05, a("Hz", "FDD")),
         "frequency_efdd": (("record", "mode"), f, a("Hz", "EFDD")),
         "damping_efdd": (("record", "mode"), np.full((2, n), 0.015), a("1", "damping")),
         "singular_index": (("record", "mode"), np.zeros((2, n), int), a("1", "sv"))}
    if paired:
        v.update({"fe_mode": (("record", "mode"), np.tile(np.arange(1, n + 1) * 2, (2, 1)),
                              a("1", "FE mode")),
                  "fe_frequency": (("record", "mode"), f * 0.98, a("Hz", "FE")),
                  "mac_prior": (("record", "mode"), np.full((2, n), 0.97), a("1", "MAC"))})
    cv.write_dataset(xr.Dataset(v, coords={"record": ("record", ["first", "whole"], a("1", "r")),
                                           "mode": ("mode", np.arange(1, n + 1), a("1", "m"))},
                                attrs={"conversion": "OPTME_INV", "conversion_note": note}),
                     case_file(folder, "modal_id"))


def _twin(folder, f, *, baseline="", f0=None):
    n = len(f)
    v = {"experiment_frequency": ("mode", f, a("Hz", "exp")),
         "initial_frequency": ("mode", np.asarray(f) * 0.97, a("Hz", "init")),
         "tuned_frequency": ("mode", np.asarray(f) * 1.001, a("Hz", "tuned")),
         "initial_mac": ("mode", np.full(n, 0.9), a("1", "mac")),
         "tuned_mac": ("mode", np.full(n, 0.99), a("1", "mac"))}
    if baseline:
        v.update({"baseline_frequency": ("mode", f0, a("Hz", "base")),
                  "frequency_change": ("mode", 100 * (np.asarray(f) / f0 - 1), a("%", "chg")),
                  "mac_baseline": ("mode", np.full(n, 0.98), a("1", "mac"))})
    cv.write_dataset(xr.Dataset(v, coords={"mode": ("mode", np.arange(1, n + 1), a("1", "m"))},
                                attrs={"baseline": baseline, "E_over_rho_factor": 1.04,
                                       "G_over_E_factor": 0.99}),
                     case_file(folder, "twin"))


F0, F1 = np.array([4.0, 11.0, 19.5]), np.array([3.9, 10.9])


@pytest.fixture
def cases(tmp_outputs):
    for c in ("visit0", "visit1", "empty"):
        (user_cases_dir() / c).mkdir(parents=True)
        (user_cases_dir() / c / "case.yaml").write_text("case: {}\n")
    v0, v1 = (case_dir(c, PROFILE, "user") for c in ("visit0", "visit1"))
    _modal(v0, F0, paired=True, note="reference sensors: the Eq. 10 fit")
    cv.write_dataset(xr.Dataset({"error_initial": ((), 2.5e-4, a("m", "before")),
                                 "error_optimised": ((), 0.8e-4, a("m", "after"))}),
                     case_file(v0, "geometry_optimisation"))
    _twin(v0, F0)
    _modal(v1, F1, paired=False, note="no reference sensors")
    _twin(v1, F1, baseline="visit0", f0=F0[:2])
    return v0, v1


def test_found_modes_are_the_whole_records_in_the_tables_units(cases):
    v0, v1 = cases
    t = ur.found_modes_table(cv.open_dataset(case_file(v0, "modal_id")))
    np.testing.assert_allclose(t["EFDD [Hz]"], F0)                 # the last record
    np.testing.assert_allclose(t["FDD [Hz]"], F0 + 0.05)
    np.testing.assert_allclose(t["damping [%]"], 1.5)
    assert list(t["singular value"]) == [1, 1, 1]                   # 1-based
    assert list(t["FE mode"]) == [2, 4, 6] and list(t.index) == [1, 2, 3]
    np.testing.assert_allclose(t["FE [Hz]"], 0.98 * F0)
    assert "FE mode" not in ur.found_modes_table(cv.open_dataset(case_file(v1, "modal_id")))


def test_only_cases_with_saved_modes_are_reported(cases):
    assert ur.user_cases_with_results(PROFILE) == ["visit0", "visit1"]
    assert ur.user_cases_with_results(PROFILE, ["visit1", "empty"]) == ["visit1"]
    assert ur.user_cases_with_results("full") == []


def test_the_summary_shows_each_cases_saved_numbers(cases):
    s = ur.user_summary(PROFILE, ["visit0", "visit1"])
    assert list(s.index) == ["visit0", "visit1"]
    assert list(s["baseline"]) == ["-", "visit0"]
    assert s.loc["visit0", "Eq. 10 before [1e-4 m]"] == pytest.approx(2.5)
    assert s.loc["visit0", "Eq. 10 after [1e-4 m]"] == pytest.approx(0.8)
    assert np.isnan(s.loc["visit1", "Eq. 10 after [1e-4 m]"])    # no reference sensors
    assert list(s["modes found"]) == [3, 2]
    assert s.loc["visit1", "why"] == "no reference sensors"
    assert list(s["twin E/rho factor"]) == [1.04, 1.04]


def test_the_modes_of_every_case_in_one_table(cases):
    m = ur.user_modes(PROFILE, ["visit0", "visit1"])
    assert list(m.index) == [("visit0", 1), ("visit0", 2), ("visit0", 3),
                             ("visit1", 1), ("visit1", 2)]
    np.testing.assert_allclose(m["EFDD [Hz]"], np.r_[F0, F1])
    assert ur.user_modes(PROFILE, []).empty


def test_a_later_visits_changes_against_its_baseline(cases):
    c = ur.user_changes(PROFILE, ["visit0", "visit1"])
    assert sorted({v for v, _ in c.index}) == ["visit1 vs visit0"]
    np.testing.assert_allclose(c["change [%]"], 100 * (F1 / F0[:2] - 1))
    np.testing.assert_allclose(c["baseline [Hz]"], F0[:2])
    np.testing.assert_allclose(c["this visit [Hz]"], F1)
    assert ur.user_changes(PROFILE, ["visit0"]).empty           # no baseline: no changes

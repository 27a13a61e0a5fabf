"""The case's estimator downstream of stage 05 with ``modal.method: ssi``: a mode at the
Nyquist frequency (a negative real discrete pole), the bootstrap by the same estimator,
and the chosen estimate in ``modal_id`` read by the detection and the twin — against
systems whose poles are known exactly."""
import warnings
from dataclasses import replace

import numpy as np
import pytest
import xarray as xr
from scipy.signal import lfilter

from trussnb.io.conventions import modal_estimate
from trussnb.method.detection import ModeSet
from trussnb.method.modal_id import identify_modes, ssi_cov, ssi_poles
from trussnb.method.uncertainty import bootstrap_modes, record_model, simulate_records

FS = 50.0
SHAPES = np.array([[1.0, 2.0, 2.0, 1.0], [1.0, 1.0, -1.0, -1.0], [1.0, -1.0, -1.0, 1.0]])


def _ar2(rng, f, zeta, n):
    """Discrete poles r e^(±iw), r = exp(−ζ w), w = 2π f / fs (continuous λ = fs w (−ζ ± i))."""
    w = 2 * np.pi * f / FS
    r = np.exp(-zeta * w)
    return lfilter([1.0], [1.0, -2 * r * np.cos(w), r * r], rng.standard_normal(n))


def _exact(f, zeta):
    return f * np.sqrt(1 + zeta ** 2), zeta / np.sqrt(1 + zeta ** 2)


def _with_nyquist_mode(n, seed, rho=0.97):
    """Modes at 3 and 7 Hz and one whose discrete pole is μ = −ρ (an AR(1) with a negative
    coefficient: its spectrum peaks at fs/2), so λ = fs (ln ρ + iπ) exactly."""
    rng = np.random.default_rng(seed)
    q = [_ar2(rng, 3.0, 0.01, n) / 3, _ar2(rng, 7.0, 0.02, n) / 7,
         0.05 * lfilter([1.0], [1.0, rho], rng.standard_normal(n))]
    y = np.column_stack(q) @ SHAPES
    lam = FS * (np.log(rho) + 1j * np.pi)
    return (y + 0.02 * y.std() * rng.standard_normal(y.shape),
            (abs(lam) / (2 * np.pi), -lam.real / abs(lam)))


def test_a_negative_real_pole_is_a_mode_at_the_nyquist_frequency():
    """μ = −0.97 at 50 Hz: f = 25.0012 Hz, ζ = 0.97 %; SSI reports it from most orders as
    a mode, frequency within 1e-4, damping within 15 % (σ_ln ρ / ln ρ ≈ 3.4 % at 1200 s),
    its real shape MAC > 0.999 — beside the two ordinary modes."""
    y, (f_n, z_n) = _with_nyquist_mode(60_000, seed=0)
    res = ssi_cov(y, FS, f_range=(0.5, FS / 2))
    assert len(res.modes) == 3
    top = res.modes[-1]
    assert abs(top.frequency / f_n - 1) < 1e-4 and abs(top.damping / z_n - 1) < 0.15
    assert top.mpc > 0.999 and abs(np.dot(top.shape, SHAPES[2])) ** 2 / 4 > 0.999
    assert top.n_poles >= 0.5 * len(res.poles.orders)
    fn, _ = _exact(np.array([3.0, 7.0]), np.array([0.01, 0.02]))
    np.testing.assert_allclose([m.frequency for m in res.modes[:2]], fn, rtol=2e-3)
    # an upper limit below fs/2 excludes it, as it excludes any pole above the limit
    p = ssi_poles(y, FS, f_range=(0.5, 20.0))
    assert not p.physical[p.frequency > 20.0].any()


def test_the_bootstrap_takes_each_mode_from_the_estimator_that_gave_it():
    """Bands, method "ssi": the mode's interval is of its SSI estimate, and each bootstrap
    record's sample is that record's SSI estimate (NaN where SSI missed it there), never
    EFDD's; with the robust method the samples are the records' EFDD estimates. Checked
    by identifying the bootstrap's own records (same seed) again."""
    rng = np.random.default_rng(4)
    n = 20_000
    y = np.column_stack([_ar2(rng, f, z, n) / f for f, z in
                         ((3.0, 0.01), (7.0, 0.02), (12.0, 0.015))]) @ SHAPES
    y += 0.02 * y.std() * rng.standard_normal(y.shape)
    bands = [(2.5, 3.5), (6.0, 8.0), (11.0, 13.0)]
    fn, zn = _exact(np.array([3.0, 7.0, 12.0]), np.array([0.01, 0.02, 0.015]))
    for method in ("ssi", "robust"):
        def identify(rec, method=method):
            return identify_modes(rec, FS, bands, nperseg=512, reference_shapes=list(SHAPES),
                                  method=method)
        modes = identify(y)
        u, smp = bootstrap_modes(y, FS, modes, identify, n_boot=12, level=0.9, nperseg=512,
                                 seed=3, return_samples=True, others=False)
        model = record_model(y, FS, modes, nperseg=512)
        again = [identify(r) for r in simulate_records(model, 12, seed=3)]
        key = "ssi" if method == "ssi" else "efdd"
        want = np.array([[getattr(m, f"frequency_{key}") for m in got] for got in again])
        np.testing.assert_array_equal(smp["frequency"], want)
        np.testing.assert_array_equal(model.frequency,
                                      [getattr(m, f"frequency_{key}") for m in modes])
        # the classic random error of a frequency, f √(ζ / (2π f T)): the SE within a
        # factor 4 of it (EFDD's measured 1.5–3.2 times it on the truss's records)
        classic = fn * np.sqrt(zn / (2 * np.pi * fn * n / FS))
        for k in range(3):
            assert abs(fn[k] - modes[k].frequency) < 4 * u[k].frequency_se
            assert 0.25 * classic[k] < u[k].frequency_se < 4 * classic[k], (method, k)
        if method == "ssi":
            assert all(m.frequency == m.frequency_ssi for m in modes)


def test_a_mode_only_ssi_found_is_bootstrapped_and_kept():
    """Stage 05's bootstrap of a found mode that has no EFDD estimate (only SSI's): it is
    modelled at SSI's frequency and gets an interval (before, it was left out)."""
    from trussnb.stages.identify import Estimator, _bootstrap, _finite

    y, (f_n, _) = _with_nyquist_mode(20_000, seed=2)
    est = Estimator.of_record(FS, 512, "ssi", ("z",), np.ones(4, bool), False)
    modes = est.identify(y)
    assert abs(modes[-1].frequency_ssi / f_n - 1) < 1e-4
    modes[-1] = replace(modes[-1], frequency_efdd=float("nan"), damping_efdd=float("nan"))
    assert len(_finite(modes)) == 3
    per, F, _, _ = _bootstrap(y, est, modes, 12, 0.9, 1, est.at_points, others=False)
    assert set(per) == {0, 1, 2}
    assert np.isfinite(per[2].frequency_se) and per[2].frequency_se < 1e-3 * f_n
    assert abs(np.nanmean(F[:, 2]) / f_n - 1) < 1e-4


def _modal(with_estimate: bool) -> xr.Dataset:
    f_efdd = np.array([[3.0, np.nan, 12.0]])
    ds = xr.Dataset({"frequency_efdd": (("record", "mode"), f_efdd),
                     "damping_efdd": (("record", "mode"), [[0.01, np.nan, 0.015]]),
                     "shape": (("record", "mode", "point"), SHAPES[None] / 2),
                     "frequency_boot": (("record", "boot", "mode"), np.ones((1, 5, 3))),
                     "shape_boot": (("record", "boot", "mode", "point"),
                                    np.ones((1, 5, 3, 4)))},
                    coords={"record": ["whole"], "mode": [1, 2, 3], "point": [1, 2, 3, 4]})
    if with_estimate:
        ds["frequency_estimate"] = (("record", "mode"), [[3.01, 7.02, 12.0]])
        ds["damping_estimate"] = (("record", "mode"), [[0.011, 0.02, 0.015]])
    return ds


def test_the_detection_reads_the_cases_estimate():
    """A modal_id with the estimate (modal.method: ssi): the detection's modes are its
    frequencies — a mode only SSI found (EFDD NaN) included; without it, EFDD's."""
    np.testing.assert_array_equal(ModeSet.from_modal_id(_modal(True)).frequency,
                                  [3.01, 7.02, 12.0])
    np.testing.assert_array_equal(ModeSet.from_modal_id(_modal(False)).frequency,
                                  [3.0, np.nan, 12.0])
    np.testing.assert_array_equal(modal_estimate(_modal(True), "damping").values,
                                  [[0.011, 0.02, 0.015]])
    with pytest.raises(ValueError, match="frequency' or 'damping"):
        modal_estimate(_modal(True), "shape")


def test_the_spec_truss_estimator_splits_the_pair_near_nyquist():
    """The paper world's truth record (60 s, 120 Hz, a tune seed): V3 at 57.44 Hz and the
    mode at 59.98 Hz (MAC 0.996 at the sensors, its poles negative real ones) are two
    SSI modes; stage 05's estimator with ``modal.method: ssi`` (40 block rows) gives V3
    SSI's frequency within 0.5 % (report seeds: 17 of 20 did), and the default method's
    estimator is identify_modes' robust one, unchanged (no SSI, no SSI settings)."""
    from trussnb.evaluate.damage_study import truth_modes, truth_record
    from trussnb.stages.identify import SPEC_SSI, Estimator

    truth = truth_modes("paper", "undamaged")
    f_v3, f_next = truth.frequency[10], truth.frequency[11]
    y = truth_record(truth, 60.0, 500_000)
    est = Estimator.of_record(120.0, 512, "ssi", ("z",), np.ones(16, bool), True)
    assert est.ssi == SPEC_SSI
    res = ssi_cov(y, 120.0, f_range=(2 * 120 / 512, 60.0), **SPEC_SSI)
    near = [m for m in res.modes if m.frequency > 55]
    assert len(near) == 2
    assert abs(near[0].frequency / f_v3 - 1) < 5e-3 and abs(near[1].frequency / f_next - 1) < 1e-3
    fd = res.poles.frequency * np.sqrt(1 - res.poles.damping ** 2)
    assert np.isclose(fd[near[1].members], 60.0, rtol=1e-9).mean() > 0.9
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v3 = est.identify(y)[2]
        robust = Estimator.of_record(120.0, 512, "robust", ("z",), np.ones(16, bool), True)
        assert robust.ssi is None
        got = robust.identify(y)
        want = identify_modes(y, 120.0, robust.bands, nperseg=512,
                              reference_shapes=robust.reference_shapes)
    assert abs(v3.frequency_ssi / f_v3 - 1) < 5e-3 and v3.frequency == v3.frequency_ssi
    assert [m.frequency_efdd for m in got] == [m.frequency_efdd for m in want]
    assert all(np.isnan(m.frequency_ssi) for m in got)


def _truth_displacement(folder, T, seed):
    """A displacement file of the paper world's truth record (120 Hz, z at the 16
    sensors, one conversion), as stage 04 writes it."""
    from trussnb.evaluate.damage_study import truth_modes, truth_record
    from trussnb.io import conventions as cv
    from trussnb.io.case import case_file
    from trussnb.model.structure import build_truss

    truth = truth_modes("paper", "undamaged")
    z = truth_record(truth, T, seed)
    n, P = z.shape
    d = np.zeros((1, 3, n, P))
    d[0, 2] = z
    a = cv.attrs("1", "test")
    ds = xr.Dataset({"displacement": (("conversion", "component", "time", "point"), d,
                                      cv.attrs("m", "displacement"))},
                    coords={"conversion": ("conversion", ["proposed"], a),
                            "component": ("component", ["x", "y", "z"], a),
                            "time": ("time", np.arange(n) / 120.0, cv.attrs("s", "time")),
                            "point": ("point", np.arange(1, P + 1), a),
                            "node": ("point", build_truss().sensor_nodes, a)})
    folder.mkdir(parents=True, exist_ok=True)
    cv.write_dataset(ds, case_file(folder, "displacement"))
    return truth


@pytest.mark.parametrize("method", ["ssi", "robust"])
def test_stage_05_stores_the_cases_estimate_and_bootstraps_it(tmp_path, method):
    """Stage 05 on a 60-s truth record: with modal.method ssi, ``frequency_estimate`` is
    SSI's (V3 within 0.5 % of the truth's 57.44 Hz) beside EFDD's, and the intervals and
    bootstrap samples are of it (centred on it within 3 SE); the robust method writes no
    SSI variable and its intervals are of EFDD's."""
    from trussnb.io.params import load_params
    from trussnb.stages.identify import identify_case, uncertainty_table

    truth = _truth_displacement(tmp_path / "case", 60.0, 500_000)
    p = load_params("undamaged", "quick", overrides={
        "modal.method": method, "modal.bootstrap": 10, "modal.first_samples": 0,
        "modal.conversion": "proposed"})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = identify_case(p, tmp_path / "case", write=False)
    r = ds.isel(record=-1)
    f = modal_estimate(r).values
    if method == "ssi":
        np.testing.assert_array_equal(f, np.where(np.isfinite(r.frequency_ssi), r.frequency_ssi,
                                                  r.frequency_efdd))
        assert abs(r.frequency_ssi.values[2] / truth.exact[2] - 1) < 5e-3
        assert "estimate" in r.frequency_boot.attrs["long_name"]
        assert list(uncertainty_table(ds).columns)[0] == "estimate [Hz]"
    else:
        assert "frequency_ssi" not in ds and "frequency_estimate" not in ds
        np.testing.assert_array_equal(f, r.frequency_efdd.values)
        assert "EFDD" in r.frequency_boot.attrs["long_name"]
    centre = 0.5 * (r.frequency_ci_low + r.frequency_ci_high).values
    se = r.frequency_se.values
    assert np.all(np.abs(centre + r.frequency_bias.values - f) < 1e-9 * f)
    assert np.all(np.abs(np.nanmean(r.frequency_boot.values, 0) - f) < 3 * se + 1e-9)


def test_other_modes_by_ssi_include_the_nyquist_neighbour():
    """The bootstrap's model of a record whose tracked modes are 3 and 7 Hz: with ``ssi``
    the other modes are SSI's clusters — the mode at the Nyquist frequency among them, at
    its exact 25.0012 Hz — and a tracked mode is never among them."""
    from trussnb.method.uncertainty import other_modes

    y, (f_n, _) = _with_nyquist_mode(20_000, seed=5)
    tracked = [m for m in identify_modes(y, FS, nperseg=512, method="ssi")
               if m.frequency < 10]
    assert len(tracked) == 2
    oth = other_modes(y, FS, tracked, nperseg=512, ssi={})
    assert [round(m.frequency / f_n, 4) for m in oth] == [1.0]

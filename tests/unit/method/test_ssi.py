"""SSI-cov (trussnb.method.modal_id._ssi) and identify_modes(method="ssi"), against
systems whose poles are known exactly: second-order recursions with given discrete
poles, and the synthetic deck records of trussnb.synth.oma_records."""
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
from scipy.signal import lfilter

from trussnb.method.modal_id import (ModalIDError, identify_modes, mac, ssi_cov, ssi_poles,
                                     svd_spectrum)
from trussnb.method.modal_id._ssi import _correlations, _mpc, _toeplitz
from trussnb.synth.oma_records import close_pair_deck, modal_record

FS = 50.0


def _ar2_mode(rng, f, zeta, n):
    """A response whose discrete poles are exactly r e^(±iw), r = exp(−ζ w), w = 2π f / fs:
    continuous λ = fs (ln r ± i w) = fs w (−ζ ± i), hence f_n = f √(1 + ζ²) and
    ζ_n = ζ / √(1 + ζ²) exactly."""
    w = 2 * np.pi * f / FS
    r = np.exp(-zeta * w)
    return lfilter([1.0], [1.0, -2 * r * np.cos(w), r * r], rng.standard_normal(n))


def _exact(f, zeta):
    return f * np.sqrt(1 + zeta ** 2), zeta / np.sqrt(1 + zeta ** 2)


SHAPES = np.array([[1.0, 2.0, 2.0, 1.0], [1.0, 1.0, -1.0, -1.0], [1.0, -1.0, -1.0, 1.0]])


def _three_modes(n, seed=0, noise=0.02):
    rng = np.random.default_rng(seed)
    freqs, zetas = np.array([3.0, 7.0, 12.0]), np.array([0.01, 0.02, 0.015])
    q = np.column_stack([_ar2_mode(rng, f, z, n) / f for f, z in zip(freqs, zetas)])
    y = q @ SHAPES
    return y + noise * y.std() * rng.standard_normal(y.shape), freqs, zetas


def test_correlations_are_the_direct_sums():
    y = np.random.default_rng(1).standard_normal((300, 3))
    R = _correlations(y, 7)
    for k in range(7):
        direct = sum(np.outer(y[t + k], y[t]) for t in range(300 - k)) / (300 - k)
        np.testing.assert_allclose(R[k], direct, rtol=1e-10, atol=1e-12)


def test_the_toeplitz_blocks_are_the_correlations_at_lag_i_plus_p_minus_q():
    R = np.arange(6 * 2 * 2, dtype=float).reshape(6, 2, 2)
    T = _toeplitz(R, 3)
    for p in range(3):
        for q in range(3):
            np.testing.assert_array_equal(T[2 * p:2 * p + 2, 2 * q:2 * q + 2], R[3 + p - q])


def test_mpc_is_one_for_a_real_shape_and_zero_for_a_circular_one():
    phi = np.array([[1.0, -2.0, 0.5], [1.0, 1j, 0.0]]) * np.exp(0.7j)
    np.testing.assert_allclose(_mpc(phi), [1.0, 0.0], atol=1e-12)


def test_poles_of_an_analytic_damped_system():
    """Three modes with exactly known poles, 2000 s: frequency within 0.2 % and damping
    within 10 % (3.5 standard errors: sigma_zeta/zeta ~ 1/sqrt(2 pi zeta f T) = 2.9 % for
    the 3 Hz mode), shapes MAC > 0.999, each mode from most of the orders."""
    y, freqs, zetas = _three_modes(100_000)
    res = ssi_cov(y, FS, f_range=(0.5, FS / 2))
    assert len(res.modes) == 3
    fn, zn = _exact(freqs, zetas)
    got_f = np.array([m.frequency for m in res.modes])
    got_z = np.array([m.damping for m in res.modes])
    np.testing.assert_allclose(got_f, fn, rtol=2e-3)
    np.testing.assert_allclose(got_z, zn, rtol=0.10)
    for m, phi in zip(res.modes, SHAPES):
        assert mac(m.shape, phi) > 0.999
        assert m.mpc > 0.99
        assert m.n_poles >= 0.5 * len(res.poles.orders)
    # every pole labelled with a mode is stable and physical
    lab = res.labels >= 0
    assert np.all(res.poles.stable[lab] & res.poles.physical[lab])
    assert sorted(set(res.labels[lab])) == [0, 1, 2]


def test_a_pole_is_stable_only_if_the_order_before_has_it():
    y, freqs, _ = _three_modes(40_000)
    p = ssi_poles(y, FS, f_range=(0.5, FS / 2))
    first = p.order == p.orders[0]
    assert not p.stable[first].any()            # nothing to compare the first order with
    fn = _exact(freqs, np.zeros(3))[0]
    for f in fn:                                # each true mode: stable poles at high orders
        near = np.abs(p.frequency - f) < 0.01 * f
        assert p.stable[near & (p.order >= 20)].sum() >= 10


def test_two_modes_one_spectral_line_apart_are_two_modes():
    """5.0 and 5.1 Hz (one line of a 512-sample Welch spectrum at 50 Hz), orthogonal shapes."""
    rng = np.random.default_rng(3)
    n = 20_000
    y = (np.outer(_ar2_mode(rng, 5.0, 0.01, n), [1.0, 1.0, 1.0, 1.0])
         + np.outer(_ar2_mode(rng, 5.1, 0.01, n), [1.0, 1.0, -1.0, -1.0]))
    y += 0.02 * y.std() * rng.standard_normal(y.shape)
    res = ssi_cov(y, FS, f_range=(0.5, FS / 2))
    fn = _exact(np.array([5.0, 5.1]), np.full(2, 0.01))[0]
    assert len(res.modes) == 2
    np.testing.assert_allclose([m.frequency for m in res.modes], fn, rtol=3e-3)
    assert mac(res.modes[0].shape, [1, 1, 1, 1]) > 0.99
    assert mac(res.modes[1].shape, [1, 1, -1, -1]) > 0.99


def test_no_mode_from_drift_or_below_two_spectral_lines():
    """A random walk and an offset on every channel: SSI gives no mode below 2 lines
    (2 fs / nperseg), nor does the FDD picker; SSI finds the three modes, FDD only true
    ones (the drift's leakage may hide the weakest)."""
    y, freqs, _ = _three_modes(30_000, seed=4)
    rng = np.random.default_rng(5)
    y = y + 3.0 * y.std() * np.cumsum(rng.standard_normal((len(y), 1)), 0) / np.sqrt(len(y)) \
        + 10.0 * y.std()
    fn = _exact(freqs, np.zeros(3))[0]
    for method in ("ssi", "robust"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            modes = identify_modes(y, FS, nperseg=512, method=method)
        got = np.array([m.frequency for m in modes])
        assert got.min() >= 2 * FS / 512, (method, got)
        assert all(np.isfinite(m.damping) and m.damping > 0 for m in modes)
        for g in got:
            assert np.min(np.abs(fn - g)) < 0.005 * g, (method, got)
        assert method != "ssi" or len(got) == 3




def test_identify_ssi_finds_the_close_pair_and_carries_both_estimates():
    """The deck of bench_auto_modes (a pair 1.5 lines apart), 130 s: all six modes by SSI
    within 0.6 % (about 2.5 standard errors of the 2 Hz pair), each with its EFDD
    estimate where EFDD has a bell; the separated modes' two estimates agree within 1 %."""
    fs, nperseg = 100.0, 1024
    case = close_pair_deck(fs, nperseg)
    y = modal_record(case, fs, 13_000, seed=11)
    modes = identify_modes(y, fs, nperseg=nperseg, method="ssi")
    truth = np.sort(case.frequencies)
    assert len(modes) == 6
    np.testing.assert_allclose([m.frequency_ssi for m in modes], truth, rtol=6e-3)
    for m in modes:
        assert 0 < m.damping_ssi < 0.02 and m.mpc_ssi > 0.95
        assert m.frequency == m.frequency_ssi and m.damping == m.damping_ssi
    for m in modes[2:]:                         # 6.3 … 17 Hz: FDD/EFDD resolves them
        assert abs(m.frequency_efdd / m.frequency_ssi - 1) < 0.01
        assert abs(m.frequency_fdd - m.frequency_ssi) <= fs / nperseg
    order = np.argsort(case.frequencies)
    for m, phi in zip(modes, case.shapes[order]):
        assert mac(m.shape, phi) > 0.98


def test_identify_ssi_drops_the_ghosts_of_a_frame_hold_pattern():
    """Every fifth frame a copy of the one before (P = 5 at 100 Hz): copies of the modes
    at |±f_r + m fs/5| appear (3.0 Hz from 17 Hz, 7.0 Hz from 13 Hz …); the modes
    reported are the six true ones."""
    fs = 100.0
    case = close_pair_deck(fs, 1024)
    y = modal_record(case, fs, 13_000, seed=3)
    n = np.arange(len(y))
    y = y[np.minimum((n // 5) * 5 + np.array([0, 0, 2, 3, 4])[n % 5], len(y) - 1)]
    plain = ssi_cov(y, fs, f_range=(2 * fs / 1024, fs / 2))
    assert len(plain.modes) > 10                # the ghosts are there before the filter
    with pytest.warns(UserWarning, match="ghosts of a frame-hold pattern"):
        modes = identify_modes(y, fs, nperseg=1024, method="ssi")
    np.testing.assert_allclose([m.frequency for m in modes], np.sort(case.frequencies),
                               rtol=6e-3)


def test_identify_ssi_with_bands_keeps_the_band_pick_and_adds_ssi():
    y, freqs, zetas = _three_modes(30_000, seed=6)
    bands = [(2.5, 3.5), (6.0, 8.0), (11.0, 13.0)]
    robust = identify_modes(y, FS, bands, nperseg=512, reference_shapes=list(SHAPES))
    both = identify_modes(y, FS, bands, nperseg=512, reference_shapes=list(SHAPES),
                          method="ssi")
    fn, zn = _exact(freqs, zetas)
    for r, b, f, z in zip(robust, both, fn, zn):
        assert b.frequency_efdd == r.frequency_efdd and b.peak_index == r.peak_index
        assert abs(b.frequency_ssi / f - 1) < 3e-3
        assert abs(b.damping_ssi / z - 1) < 0.25
    assert np.isnan(robust[0].frequency_ssi)
    with pytest.warns(UserWarning, match="no SSI mode in 20-24 Hz"):
        out = identify_modes(y, FS, [(20.0, 24.0)], nperseg=512, method="ssi")
    assert np.isnan(out[0].frequency_ssi) and np.isfinite(out[0].frequency_fdd)


def test_ssi_needs_the_record_and_two_channels():
    y, _, _ = _three_modes(5000)
    spec = svd_spectrum(y, FS, nperseg=512)
    with pytest.raises(ModalIDError, match="method 'ssi' needs the record"):
        identify_modes(None, FS, method="ssi", spectrum=spec)
    with pytest.raises(ModalIDError, match="at least 2 channels"):
        ssi_poles(y[:, :1], FS)
    with pytest.raises(ModalIDError, match="too short"):
        ssi_poles(y[:200], FS, block_rows=32)


def test_the_same_numbers_with_one_or_two_blas_threads():
    code = ("import numpy as np, sys; sys.path.insert(0, %r); from test_ssi import "
            "_three_modes; from trussnb.method.modal_id import ssi_cov; "
            "y = _three_modes(20000)[0]; r = ssi_cov(y, 50.0, f_range=(0.5, 25)); "
            "print(repr([(m.frequency, m.damping) for m in r.modes]))"
            % os.path.dirname(__file__))
    out = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads)
        out.append(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                  text=True, timeout=120, check=True).stdout)
    assert out[0] == out[1] and out[0].startswith("[(")


def test_a_case_may_choose_ssi_and_stage_05s_estimator_runs_it():
    """modal.method: ssi passes the schema and its typed section; stage 05's Estimator
    without a prior (a user's structure) returns SSI's modes, each with both estimates;
    an unknown method is still refused."""
    from trussnb.io.method_params import MethodParamsError, ModalParams
    from trussnb.io.params import ParamsError, load_params
    from trussnb.stages.identify import Estimator

    p = load_params("undamaged", "quick", overrides={"modal.method": "ssi"})
    assert p.typed(ModalParams).method == "ssi"
    with pytest.raises((ParamsError, MethodParamsError)):
        load_params("undamaged", "quick", overrides={"modal.method": "lscf"})
    y, freqs, zetas = _three_modes(30_000, seed=8)
    est = Estimator.of_record(FS, 512, "ssi", ("z",), np.ones(4, bool), False)
    modes = est.identify(est.channels([y]))
    fn, zn = _exact(freqs, zetas)
    np.testing.assert_allclose([m.frequency_ssi for m in modes], fn, rtol=3e-3)
    np.testing.assert_allclose([m.damping_ssi for m in modes], zn, rtol=0.25)
    np.testing.assert_allclose([m.frequency_efdd for m in modes], fn, rtol=5e-3)

"""FDD / EFDD on synthetic multi-degree-of-freedom responses made here, with known modes."""
import warnings

import numpy as np
import pytest
import xarray as xr

from trussnb.evaluate.long_record import random_error_limit, record_convergence
from trussnb.method.modal_id import (ModalIDError, correlation_coefficient, efdd, fdd, identify_modes,
                              mac, projected_spectrum, sdof_model_spectrum, svd_spectrum)
from trussnb.synth.response import integrate_modal

FS = 120.0
#: The Welch segment these records were designed for (resolution FS / 512).
NPERSEG = 512
FREQS = np.array([8.0, 27.0, 45.0])
ZETAS = np.array([0.015, 0.012, 0.018])
BANDS = [(6, 10), (24, 30), (40, 50)]


def _modal_record(seconds, freqs, zetas, shapes, *, seed=0, force_std=None, sub=8,
                  noise=1e-3):
    """y = Σ_r φ_r q_r(t), white modal forces, exact modal integration at fs·sub,
    sampled at fs without an anti-alias filter (as the PBGM's truth)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS * sub)
    w = rng.standard_normal((n, len(freqs)))
    if force_std is not None:
        w = w * np.asarray(force_std)
    q = integrate_modal(2 * np.pi * np.asarray(freqs), np.asarray(zetas), w, 1 / (FS * sub))
    y = q[::sub] @ np.asarray(shapes)          # shapes (mode, ch)
    return y + noise * y.std() * rng.standard_normal(y.shape)


def _sine_shapes(n_ch=8, orders=(1, 2, 3)):
    x = (np.arange(1, n_ch + 1) / (n_ch + 1))[:, None]
    return np.sin(np.pi * x * np.array(orders)[None, :])        # (ch, mode)


def _record(seconds, seed=0, n_ch=8):
    """Three modes with sine shapes on 8 channels, white modal forces."""
    shapes = _sine_shapes(n_ch)
    return _modal_record(seconds, FREQS, ZETAS, shapes.T, seed=seed), shapes


@pytest.mark.parametrize("method", ["robust", "classic"])
def test_fdd_within_one_bin_and_mac(method):
    y, shapes = _record(300)
    refs = [shapes[:, k] for k in range(3)]
    est = identify_modes(y, FS, BANDS, nperseg=NPERSEG, reference_shapes=refs, method=method)
    df = FS / 512
    for e, f, k in zip(est, FREQS, range(3)):
        assert abs(e.frequency_fdd - f) <= df
        assert mac(e.shape, shapes[:, k]) > 0.99


def test_efdd_below_the_bin_on_a_long_record():
    y, shapes = _record(1200, seed=1)
    est = identify_modes(y, FS, BANDS, nperseg=4096,
                         reference_shapes=[shapes[:, k] for k in range(3)])
    for e, f, z in zip(est, FREQS, ZETAS):
        assert e.frequency_efdd == pytest.approx(f, rel=2e-3)
        assert e.damping_efdd == pytest.approx(z, rel=0.35)


# ----- 1. close modes: a neighbour with a similar-looking shape ----------------------------
def _close_pair(seed, n_ch=12, f_v=27.0, f_n=26.1, mac_nv=0.59):
    """A 'vertical' mode V (sin 2πx) and a neighbour N 0.9 Hz below, 1.2 times its
    force, whose shape cos α V + sin α W has MAC(N, V) = ``mac_nv``; the prior is V
    with a 12 % third-order error (MAC 0.986), as a nominal FE model would be."""
    x = np.arange(1, n_ch + 1) / (n_ch + 1)
    v = np.sin(2 * np.pi * x)
    v /= np.linalg.norm(v)
    w = np.sin(np.pi * x)
    w -= (w @ v) * v
    w /= np.linalg.norm(w)
    alpha = np.arccos(np.sqrt(mac_nv))
    nb = np.cos(alpha) * v + np.sin(alpha) * w
    e3 = np.sin(3 * np.pi * x)
    ref = v + 0.12 * e3 / np.linalg.norm(e3)
    y = _modal_record(120, [f_v, f_n], [0.012, 0.012], np.c_[v, nb].T, seed=seed,
                      force_std=[1.0, 1.2], sub=4, noise=1e-2)
    return y, v, nb, ref / np.linalg.norm(ref)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_close_neighbour_naive_pick_wrong_robust_right(seed):
    y, v, nb, ref = _close_pair(seed)
    band, df = (24.0, 30.0), FS / 512
    assert 0.5 < mac(nb, ref) < 0.8 < mac(v, ref)
    # naive: the highest s1 peak in the band is the neighbour's
    f, S, U = fdd(y, FS, nperseg=NPERSEG)
    inb = np.flatnonzero((f >= band[0]) & (f <= band[1]))
    k_naive = inb[np.argmax(S[inb, 0])]
    assert abs(f[k_naive] - 26.1) <= df
    # the classic MAC >= 0.5 gate lets the neighbour through as well
    classic = identify_modes(y, FS, [band], nperseg=NPERSEG, reference_shapes=[ref],
                             method="classic")[0]
    assert abs(classic.frequency_fdd - 26.1) <= df
    assert mac(classic.shape, v) < 0.8
    # the robust picker (MAC-tracked, gated at 0.8, smoothed) finds V
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # and without falling back
        robust = identify_modes(y, FS, [band], nperseg=NPERSEG, reference_shapes=[ref])[0]
    assert abs(robust.frequency_fdd - 27.0) <= df
    assert mac(robust.shape, v) > 0.9
    assert robust.mac_reference >= 0.8


def test_modal_filter_removes_a_known_neighbour():
    """projected_spectrum with the neighbour's shape: its peak is gone from V's
    spectrum and EFDD lands on V; the plain projection keeps MAC(V, N) of N."""
    y, v, nb, _ = _close_pair(0)
    f, S, U, G = svd_spectrum(y, FS, nperseg=NPERSEG)
    k = int(np.argmin(np.abs(f - 27.0)))
    k_n = int(np.argmin(np.abs(f - 26.1)))
    plain = projected_spectrum(G, v)
    filt = projected_spectrum(G, v, neighbours=[nb])
    assert filt[k] > 5 * filt[k_n]
    assert efdd(f, filt, None, k, FS)[0] == pytest.approx(27.0, rel=3e-3)
    assert abs(efdd(f, plain, None, k, FS)[0] / 27.0 - 1) > 5e-3


# ----- EFDD near the Nyquist frequency and its bias correction -----------------------------
@pytest.mark.parametrize("fn, zeta", [(8.27, 0.0176), (27.23, 0.0137), (57.44, 0.018)])
def test_efdd_on_the_exact_sdof_spectrum(fn, zeta):
    """On the expected Welch spectrum of an SDOF (no noise) the corrected EFDD is
    exact to 5e-4; near fs/2 the zero-crossing line is off by more than 0.5 %."""
    nperseg = 512
    f = np.fft.rfftfreq(nperseg, 1 / FS)
    s = sdof_model_spectrum(fn, zeta, FS, nperseg)
    k = int(np.argmax(s))
    f_c, z_c = efdd(f, s, None, k, FS)
    assert f_c == pytest.approx(fn, rel=5e-4)
    assert z_c == pytest.approx(zeta, rel=0.05)
    if fn > 50:
        f_zc, _ = efdd(f, s, None, k, FS, fit="zc", correct=False, level=0.0)
        assert abs(f_zc / fn - 1) > 5e-3


def test_sdof_model_spectrum_matches_welch_of_a_simulated_sdof():
    y = _modal_record(600, [57.44], [0.018], np.ones((1, 1)), seed=4, noise=0.0)
    f, S, _, _ = svd_spectrum(y, FS, nperseg=256)
    model = sdof_model_spectrum(57.44, 0.018, FS, 256)
    band = (f > 50) & (f < 59.9)
    ratio = S[band, 0] / model[band]
    assert np.std(ratio) / np.mean(ratio) < 0.12    # shape, up to the Welch scatter


# ----- 2. long records --------------------------------------------------------------------
def test_random_error_limit_formula():
    assert random_error_limit(0.015, 27.0, 600.0) == pytest.approx(
        np.sqrt(0.015 / (2 * np.pi * 27.0 * 600.0)))
    with pytest.raises(ValueError, match="> 0"):
        random_error_limit(0.0, 27.0, 10.0)


def test_record_convergence_on_a_known_three_mode_record():
    """A 400-s record of three modes at the nominal truss's frequencies, damping
    1.4-1.8 % and the FE prior's shapes: within 0.2 % (the issue's target) at
    400 s, and within 4 random limits + 0.1 % at every length (measured over 8
    seeds, the estimator's scatter is 1.5-3.2 times sqrt(zeta/(2 pi f T)))."""
    from trussnb.model.prior import fe_prior

    f_true, _, refs = fe_prior(FS)
    zeta = np.array([0.0176, 0.0137, 0.018])
    y = _modal_record(400, f_true, zeta, np.array(refs), seed=5, noise=1e-3)
    rec = xr.Dataset({"displacement": (("time", "point", "component"), y[:, :, None]),
                      "fe_frequency": ("mode", f_true), "modal_damping": ("mode", zeta)},
                     coords={"component": ["z"], "mode": [1, 2, 3]}, attrs={"fps": FS})
    c = record_convergence(rec, nperseg=512, durations=(12.0, 100.0, 400.0))
    lim = c.random_limit.values
    assert lim[0] == pytest.approx(np.sqrt(zeta / (2 * np.pi * f_true * 12.0)))
    err = np.abs(c.error.values)
    assert np.all(err <= 4 * lim + 1e-3)
    assert np.all(err[-1] < 2e-3)
    assert err[-1].mean() < err[0].mean() / 3
    with pytest.raises(ValueError, match="durations"):
        record_convergence(rec, nperseg=512, durations=(500.0,))


# ----- the rest ---------------------------------------------------------------------------
def test_eq12_equals_numpy():
    rng = np.random.default_rng(2)
    a = rng.normal(size=500)
    b = 0.7 * a + 0.3 * rng.normal(size=500)
    assert correlation_coefficient(a, b) == pytest.approx(np.corrcoef(a, b)[0, 1], rel=1e-12)


def test_bad_records():
    with pytest.raises(ModalIDError, match="the record has 40 samples, fewer than the segment"):
        fdd(np.zeros((40, 4)), FS, nperseg=512)
    y = np.random.default_rng(3).normal(size=(1000, 4))
    y[10, 2] = np.nan
    with pytest.raises(ModalIDError, match="NaN"):
        fdd(y, FS)
    y = np.random.default_rng(3).normal(size=(1000, 4))
    with pytest.raises(ModalIDError, match="method"):
        identify_modes(y, FS, [(5, 10)], method="lscf")
    with pytest.raises(ModalIDError, match="reference shape has 3 entries"):
        identify_modes(y, FS, [(5, 10)], reference_shapes=[np.ones(3)])
    with pytest.raises(ModalIDError, match="1 bands but 2"):
        identify_modes(y, FS, [(5, 10)], reference_shapes=[np.ones(4)] * 2)


# ----- inputs checked before any computation -------------------------------------------------
@pytest.fixture()
def no_spectrum(monkeypatch):
    """Any spectrum computed fails the test: the checks must come first."""
    import trussnb.method.modal_id as mid

    def fail(*a, **k):
        raise AssertionError("the spectrum was computed before the inputs were checked")
    monkeypatch.setattr(mid, "svd_spectrum", fail)
    monkeypatch.setattr(mid, "welch_csd", fail)


@pytest.mark.parametrize("fs", [0.0, -120.0, float("nan"), float("inf"), np.float64(0.0)])
def test_a_bad_sampling_rate_is_a_modal_id_error(no_spectrum, fs):
    y = np.random.default_rng(0).normal(size=(2000, 4))
    with pytest.raises(ModalIDError, match=r"fs must be a finite sampling rate > 0 Hz, got "):
        identify_modes(y, fs, [(5, 10)])
    with pytest.raises(ModalIDError, match="fs must be"):
        identify_modes(y, fs)


def test_a_sampling_rate_that_is_not_a_number(no_spectrum):
    with pytest.raises(ModalIDError, match=r"fs must be the sampling rate in Hz \(a number\), "
                                           r"got 'fast'"):
        identify_modes(np.zeros((2000, 4)), "fast")


def test_a_transposed_record_gets_a_hint(no_spectrum):
    y = np.random.default_rng(0).normal(size=(6, 5000))
    msg = (r"the record has 6 samples × 5000 channels, fewer samples than the segment length "
           r"64: did you pass \(channels, samples\)\? pass Y\.T")
    with pytest.raises(ModalIDError, match=msg):
        identify_modes(y, FS)
    with pytest.raises(ModalIDError, match=msg):
        identify_modes(y, FS, [(5, 10)])


def test_band_errors_come_before_the_spectrum(no_spectrum):
    y = np.zeros((2000, 4))
    with pytest.raises(ModalIDError, match="overlap"):
        identify_modes(y, FS, [(5, 10), (8, 12)])
    with pytest.raises(ModalIDError, match="lo < hi"):
        identify_modes(y, FS, [(10, 5)])
    with pytest.raises(ModalIDError, match="1 bands but 2"):
        identify_modes(y, FS, [(5, 10)], reference_shapes=[np.ones(4)] * 2)


def test_the_transposed_hint_is_not_given_to_a_long_record():
    """Many channels but enough samples: the record is analysed, no hint."""
    y = np.random.default_rng(1).normal(size=(100, 120))      # more channels than samples
    f, S, U = fdd(y, FS, nperseg=64)                         # but more samples than nperseg
    assert S.shape == (33, 120)
    with pytest.raises(ModalIDError, match="fewer than the segment length") as e:
        fdd(np.zeros((40, 4)), FS)
    assert "Y.T" not in str(e.value)


def test_a_short_record_gives_its_frequency_with_its_resolution_stated():
    """A 75-frame recording (0.5 s at 150 fps) of a 30 Hz vibration on three points:
    the segment is chosen from the record (64 samples, 2.3 Hz lines) and the peak is
    within a line; asked for 512 it is analysed in one segment of 75 with a warning
    that states the resolution fs / 75 = 2 Hz, and the peak is within that."""
    fs, n = 150.0, 75
    t = np.arange(n) / fs
    rng = np.random.default_rng(4)
    y = np.outer(np.sin(2 * np.pi * 30.0 * t), [1.0, 0.6, -0.4])
    y += 0.02 * rng.standard_normal(y.shape)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # the chosen segment: no warning
        est = identify_modes(y, fs, [(20.0, 40.0)])[0]
    assert abs(est.frequency_fdd - 30.0) <= fs / 64
    with pytest.warns(UserWarning, match=r"the record has 75 samples, fewer than the segment "
                                         r"length 512: it is analysed in one segment of 75 "
                                         r"samples, a resolution of 2 Hz"):
        est = identify_modes(y, fs, [(20.0, 40.0)], nperseg=512)[0]
    assert abs(est.frequency_fdd - 30.0) <= fs / 75
    with pytest.raises(ModalIDError, match="the record has 40 samples, fewer than the segment "
                                           "length 64"):
        identify_modes(y[:40], fs, [(20.0, 40.0)])

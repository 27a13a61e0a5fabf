"""FDD / EFDD on a synthetic multi-degree-of-freedom response made here."""
import numpy as np
import pytest

from trussnb.modal_id import (ModalIDError, correlation_coefficient, fdd, identify_modes, mac)
from trussnb.response import integrate_modal

FS = 120.0
FREQS = np.array([8.0, 27.0, 45.0])
ZETAS = np.array([0.015, 0.012, 0.018])


def _record(seconds, seed=0, n_ch=8):
    """Three modes with sine shapes on 8 channels, white modal forces."""
    rng = np.random.default_rng(seed)
    sub = 8
    dt = 1 / (FS * sub)
    n = int(seconds * FS * sub)
    x = (np.arange(1, n_ch + 1) / (n_ch + 1))[:, None]
    shapes = np.sin(np.pi * x * np.array([1, 2, 3])[None, :])        # (ch, mode)
    q = integrate_modal(2 * np.pi * FREQS, ZETAS, rng.standard_normal((n, 3)), dt)
    y = q[::sub] @ shapes.T
    return y + 1e-3 * y.std() * rng.standard_normal(y.shape), shapes


def test_fdd_within_one_bin_and_mac():
    y, shapes = _record(300)
    bands = [(6, 10), (24, 30), (40, 50)]
    est = identify_modes(y, FS, bands)
    df = FS / 512
    for e, f, k in zip(est, FREQS, range(3)):
        assert abs(e.frequency_fdd - f) <= df
        assert mac(e.shape, shapes[:, k]) > 0.99


def test_efdd_below_the_bin_on_a_long_record():
    y, _ = _record(1200, seed=1)
    est = identify_modes(y, FS, [(6, 10), (24, 30), (40, 50)], nperseg=4096)
    for e, f, z in zip(est, FREQS, ZETAS):
        assert e.frequency_efdd == pytest.approx(f, rel=2e-3)
        assert e.damping_efdd == pytest.approx(z, rel=0.35)


def test_eq12_equals_numpy():
    rng = np.random.default_rng(2)
    a = rng.normal(size=500)
    b = 0.7 * a + 0.3 * rng.normal(size=500)
    assert correlation_coefficient(a, b) == pytest.approx(np.corrcoef(a, b)[0, 1], rel=1e-12)


def test_bad_records():
    with pytest.raises(ModalIDError, match="fewer than the segment"):
        fdd(np.zeros((300, 4)), FS, nperseg=512)
    y = np.random.default_rng(3).normal(size=(1000, 4))
    y[10, 2] = np.nan
    with pytest.raises(ModalIDError, match="NaN"):
        fdd(y, FS)

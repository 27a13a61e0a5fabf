"""The many-seed damage study's parts (trussnb.evaluate.damage_study) on inputs whose
answer is known: hand-made modes for the records and the exact mode sets, Table 1's
damage against the nominal FE model for the truth's modes."""
import numpy as np
import pytest
from scipy import signal

from trussnb.evaluate import damage_study as st
from trussnb.io.params import load_params
from trussnb.method.detection import ModeSet
from trussnb.model.fe import FEModel, modal_analysis
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss

X = np.linspace(0.1, 0.9, 16)


def _modes(freqs=(10.0,), zeta=0.002, vertical=(0,)):
    f = np.asarray(freqs, float)
    shapes = np.array([np.sin((k + 1) * np.pi * X) for k in range(len(f))]) * 3.0
    return st.TruthModes(f, np.full(len(f), zeta), shapes, np.ones(len(f)),
                         np.asarray(vertical))


def test_the_damaged_cases_are_table1s_ten():
    assert st.damaged_cases() == [f"damage{k:02d}" for k in range(1, 11)]


def test_a_record_has_the_asked_rms_and_the_noise_models_std():
    m = _modes()
    y = st.truth_record(m, 20.0, seed=4, rms_m=2e-3)
    assert y.shape == (2400, 16)
    assert np.sqrt(np.mean(y ** 2)) == pytest.approx(2e-3, rel=1e-12)
    noisy = st.truth_record(m, 20.0, seed=4, rms_m=2e-3, noise_std_m=5e-5)
    e = noisy - y                                  # the same seed: the same structure
    assert e.std() == pytest.approx(5e-5, rel=0.03)
    assert abs(np.corrcoef(e[:-1].ravel(), e[1:].ravel())[0, 1]) < 0.03   # white


def test_a_temperature_change_moves_the_frequency_by_steels_modulus():
    """E changes by −0.03 %/°C, so f by √(1 − 3e-4 ΔT): −100 °C raises a 10-Hz mode to
    10.149 Hz; the record's spectral peak must move there (bins of 0.029 Hz)."""
    m = _modes()
    peaks = []
    for dT in (0.0, -100.0):
        y = st.truth_record(m, 120.0, seed=1, temperature_c=dT)
        f, p = signal.welch(y[:, 8], fs=120.0, nperseg=4096)
        peaks.append(f[np.argmax(p)])
    assert peaks[0] == pytest.approx(10.0, abs=0.03)
    assert peaks[1] / peaks[0] == pytest.approx(np.sqrt(1 + 3e-4 * 100), abs=0.004)


def test_the_exact_mode_set_carries_a_records_spread():
    m = _modes((5.0, 9.0, 20.0, 31.0), vertical=(0, 2, 3))
    rng = np.random.default_rng(0)
    unit = m.shapes[[0, 2, 3]] / np.linalg.norm(m.shapes[[0, 2, 3]], axis=1, keepdims=True)
    like_f = np.array([5.1, 19.7, 31.4])
    like_sh = -unit + 0.01                          # the record's signs are the other way
    fb = like_f + 0.05 * rng.standard_normal((50, 3))
    sb = like_sh + 0.01 * rng.standard_normal((50, 3, 16))
    got = st.exact_mode_set(m, ModeSet(like_f, like_sh, fb, sb))
    np.testing.assert_array_equal(got.frequency, [5.0, 20.0, 31.0])
    np.testing.assert_allclose(got.shapes, -unit, atol=1e-12)         # aligned, unit norm
    np.testing.assert_allclose(got.frequency_boot - got.frequency, fb - like_f, atol=1e-12)
    np.testing.assert_allclose(got.shape_boot - got.shapes, sb - like_sh, atol=1e-12)
    f_other, sh_other = st.exact_others(m)
    np.testing.assert_array_equal(f_other, [9.0])
    np.testing.assert_allclose(sh_other[0], m.shapes[1] / np.linalg.norm(m.shapes[1]))


def test_the_paper_truths_damage_falls_as_the_nominal_fe_model_says():
    """damage01 (Table 1: member 3 at 0.527) against the undamaged truth: every vertical
    mode falls by the nominal FE model's relative fall (the as-built model is near the
    nominal, within 0.3 % of the frequency); without its damage the case is the
    undamaged truth."""
    u = st.truth_modes("paper", "undamaged")
    d = st.truth_modes("paper", "damage01")
    assert u.frequency.max() < 60.0 and len(u.vertical) == 3
    np.testing.assert_array_equal(u.exact, u.frequency[u.vertical])
    m = FEModel.from_truss(build_truss())
    nominal = []
    for e in (None, m.damage_factors(3, 0.527)):
        fe = modal_analysis(m, n_modes=40, E=YOUNGS_MODULUS, G=SHEAR_MODULUS, density=DENSITY,
                            e_factors=e)
        nominal.append(fe.frequency.values[fe.vertical_order.values > 0][:3])
    assert np.all(d.exact < u.exact)
    np.testing.assert_allclose(d.exact / u.exact, nominal[1] / nominal[0], atol=3e-3)
    healed = st.truth_modes("paper", "damage01", e_factors=np.ones(len(m.ke_el)))
    np.testing.assert_allclose(healed.frequency, u.frequency, rtol=1e-12)
    p = load_params("undamaged", "full")
    assert np.all((u.damping >= p["excitation.damping_min"])
                  & (u.damping <= p["excitation.damping_max"]))

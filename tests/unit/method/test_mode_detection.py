"""Modes found without bands or a prior, close and merged modes, and multi-setup
records (issue 17, item 4), on synthetic records with known modes of a structure
other than the SPEC truss (a deck on two sensor lines)."""
import warnings

import numpy as np
import pytest

from trussnb.method.modal_id import ModalIDError, identify_modes, mac
from trussnb.method.mode_detection import MergedModesWarning, detect_modes
from trussnb.method.multi_setup import global_channels, identify_multi_setup, pre_ger_spectrum
from trussnb.synth.oma_records import ModalCase, deck_shapes, modal_record, multi_setup_records

FS, NPERSEG = 100.0, 1024
DF = FS / NPERSEG


def _six_modes():
    """Bending 1-3 and torsion 1-3 of a deck; torsion 1 is 1.5 lines above bending 1."""
    f = np.array([2.0, 6.3, 13.0, 2.0 + 1.5 * DF, 8.5, 17.0])
    force = (2 * np.pi * f) ** 2            # equal peak displacement responses
    return ModalCase(f, np.full(6, 0.01), deck_shapes([1, 2, 3], [1, 2, 3]),
                     force / force.max(), 0.05)


@pytest.mark.parametrize("seed", [101, 102])
def test_six_modes_with_a_close_pair_all_found(seed):
    case = _six_modes()
    y = modal_record(case, FS, 60_000, seed=seed)      # 10 min at 100 Hz, 8 channels
    with warnings.catch_warnings():
        warnings.simplefilter("error", MergedModesWarning)   # a resolved pair: no warning
        modes = identify_modes(y, FS, nperseg=NPERSEG)
    assert len(modes) == 6
    for fr, phi in zip(case.frequencies, case.shapes):
        m = min(modes, key=lambda m: abs(m.frequency_efdd - fr))
        assert abs(m.frequency_efdd / fr - 1) < 0.005, (fr, m.frequency_efdd)
        assert mac(m.shape, phi) >= 0.95, (fr, mac(m.shape, phi))
    pair = sorted(modes, key=lambda m: m.frequency_efdd)[:2]
    assert {m.singular_index for m in pair} <= {0, 1}
    assert pair[1].frequency_efdd - pair[0].frequency_efdd > DF     # kept apart


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_merged_modes_raise_the_warning(seed):
    """Bending 1 and torsion 1 0.3 lines apart: the resolution cannot tell them apart."""
    sh = deck_shapes([1, 2], [1])
    f = np.array([3.0, 7.0, 3.0 + 0.3 * DF])
    case = ModalCase(f, np.full(3, 0.01), sh, (f / 7.0) ** 2, 0.05)
    y = modal_record(case, FS, 60_000, seed=seed)
    with pytest.warns(MergedModesWarning, match="3.0"):
        modes = identify_modes(y, FS, nperseg=NPERSEG)
    assert any(abs(m.frequency_efdd - 7.0) < 0.035 for m in modes)


def test_white_noise_seldom_has_a_mode():
    """No structure, 20 records: at most 2 false modes in all (the criterion's precision
    on its tune records, 0.94 with about 5 modes each, allows 0.3 false per record)."""
    false = 0
    for seed in range(20):
        y = np.random.default_rng(seed).standard_normal((13_000, 8))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MergedModesWarning)
            false += len(identify_modes(y, FS, nperseg=NPERSEG))
    assert false <= 2


def test_detection_criterion_checked():
    y = np.random.default_rng(0).standard_normal((4096, 4))
    with pytest.raises(ModalIDError, match="coherence"):
        identify_modes(y, FS, detection={"coherence": 1.5})
    with pytest.raises(ModalIDError, match="need bands"):
        identify_modes(y, FS, reference_shapes=[np.ones(4)])


def test_bands_that_share_an_edge_are_refused():
    y = modal_record(_six_modes(), FS, 8192, seed=3)
    with pytest.raises(ModalIDError, match="overlap"):
        identify_modes(y, FS, [(1.5, 2.5), (2.5, 3.5)], nperseg=NPERSEG)
    with pytest.raises(ModalIDError, match="lo < hi"):
        identify_modes(y, FS, [(3.0, 2.0)], nperseg=NPERSEG)


def test_a_band_without_a_peak_says_so_and_names_no_shape():
    """A band on the falling flank of a mode: no local maximum; the warning says the
    mode may lie outside, and speaks of no expected shape (none was given)."""
    y = modal_record(_six_modes(), FS, 30_000, seed=4)
    with pytest.warns(UserWarning, match="no local maximum") as rec:
        (m,) = identify_modes(y, FS, [(13.3, 14.0)], nperseg=NPERSEG)
    assert not any("shape" in str(w.message) for w in rec)
    assert 13.3 <= m.frequency_fdd <= 13.45       # the band's highest line: next to 13 Hz


def test_detect_modes_follows_a_mode_from_s1_into_s2():
    """Where two modes cross, the shape passes between s₁ and s₂; the branch keeps it,
    so the close mode that is never the largest still has its own peak."""
    from trussnb.method.modal_id import svd_spectrum

    case = _six_modes()
    f, S, U, _ = svd_spectrum(modal_record(case, FS, 60_000, seed=7), FS, nperseg=NPERSEG)
    found = detect_modes(f, S, U, f_range=(1.5, 2.6))
    assert len(found) == 2
    for m, phi in zip(found, case.shapes[[0, 3]]):
        assert mac(m.shape, phi) > 0.95


# ----- multi-setup (PreGER) ---------------------------------------------------------
def _multi_setup(seed=3):
    sh = deck_shapes([1, 2, 3], [1, 2], n_stations=6)          # 12 global channels
    f = np.array([2.0, 6.3, 13.0, 3.1, 9.0])
    case = ModalCase(f, np.full(5, 0.01), sh, (f / 13.0) ** 2, 0.05)
    refs, roving = [0, 5], [[1, 2, 3, 4], [6, 7, 8], [9, 10, 11]]
    recs = multi_setup_records(case, roving, refs, FS, 20_000, seed=seed, levels=[1.0, 2.0, 0.5])
    order = [*refs, *[c for r in roving for c in r]]
    return case, recs, order


def test_pre_ger_matches_pyoma2():
    """The global spectrum equals pyOMA2's SD_PreGER; the global shapes its FDD_MS's."""
    import logging

    pytest.importorskip("pyoma2", reason="pyoma-2 is pinned in requirements.txt")
    from pyoma2.algorithms.fdd import FDD_MS
    from pyoma2.functions.fdd import SD_PreGER
    from pyoma2.functions.gen import pre_multisetup
    from pyoma2.setup.multi import MultiSetup_PreGER

    logging.disable(logging.WARNING)
    case, recs, order = _multi_setup()
    refs = [[0, 1]] * 3
    f, S, U, G = pre_ger_spectrum(recs, [0, 1], FS, nperseg=512)
    f2, Sy = SD_PreGER(pre_multisetup(recs, refs), FS, nxseg=512, pov=0.5, method="per")
    np.testing.assert_allclose(f, f2)
    assert np.abs(G - np.moveaxis(Sy, 2, 0)).max() < 1e-9 * np.abs(G).max()
    modes = identify_multi_setup(recs, [0, 1], FS, nperseg=512)
    assert len(modes) == 5
    ms = MultiSetup_PreGER(fs=FS, ref_ind=refs, datasets=recs)
    ms.add_algorithms(FDD_MS(name="fdd", nxseg=512, method_SD="per", pov=0.5))
    ms.run_all()
    ms.mpe("fdd", sel_freq=[m.frequency_fdd for m in modes], DF=0.1)
    res = ms["fdd"].result
    np.testing.assert_allclose(res.Fn, [m.frequency_fdd for m in modes])
    for j, m in enumerate(modes):
        assert mac(res.Phi[:, j], m.shape) > 0.9999
        fr = case.frequencies[np.argmin(abs(case.frequencies - m.frequency_efdd))]
        assert mac(m.shape, case.shapes[list(case.frequencies).index(fr)][order]) > 0.999


def test_pre_ger_rescales_the_setups():
    """Setups excited 4× apart in level: the merged shape is still the true global one
    (a naive concatenation of per-setup shapes would not be)."""
    case, recs, order = _multi_setup(seed=11)
    assert global_channels(recs, [0, 1])[:3] == [(0, 0), (0, 1), (0, 2)]
    modes = identify_multi_setup(recs, [0, 1], FS, nperseg=512)
    for m in modes:
        i = np.argmin(abs(case.frequencies - m.frequency_efdd))
        assert mac(m.shape, case.shapes[i][order]) > 0.999


def test_multi_setup_bad_input():
    _, recs, _ = _multi_setup()
    with pytest.raises(ModalIDError, match="same reference"):
        pre_ger_spectrum(recs, [[0, 1], [0, 1], [0]], FS)
    with pytest.raises(ModalIDError, match="at least 2 setups"):
        pre_ger_spectrum(recs[:1], [0, 1], FS)
    with pytest.raises(ModalIDError, match="not distinct channels"):
        pre_ger_spectrum(recs, [0, 9], FS)


def test_one_mode_whose_efdd_fails_does_not_lose_the_others(monkeypatch):
    """EFDD raising on one found mode: that mode is not reported (a mode needs a finite
    damping fit: issue 31, the drift line reported with NaN damping), with warnings
    naming it; the others are fitted."""
    import trussnb.method.modal_id as mid

    case = _six_modes()
    y = modal_record(case, FS, 30_000, seed=5)
    real = mid.efdd

    def flaky(f, s, u, k, fs, **kw):
        if abs(f[k] - 8.5) < 0.2:
            raise ModalIDError("the SDOF correlation function has too few zero crossings")
        return real(f, s, u, k, fs, **kw)
    monkeypatch.setattr(mid, "efdd", flaky)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        modes = identify_modes(y, FS, nperseg=NPERSEG)
    text = [str(w.message) for w in rec]
    assert any("EFDD failed" in t for t in text)
    assert any("not taken as modes" in t and "8.49" in t for t in text)
    assert not any(abs(m.frequency_fdd - 8.5) < 0.2 for m in modes)
    assert all(np.isfinite(m.frequency_efdd) for m in modes)
    truth = sorted(case.frequencies[np.abs(case.frequencies - 8.5) >= 0.2])
    assert len(modes) == len(truth)
    np.testing.assert_allclose([m.frequency_efdd for m in modes], truth, rtol=0.01)


# ----- one channel: automatic picking refused, bands allowed --------------------------------
@pytest.mark.parametrize("shape", [(5000,), (5000, 1)])
def test_one_channel_of_noise_is_refused_without_bands(shape):
    """One channel cannot tell a mode from noise (every 'shape' is one value, coherent at
    every line): on white noise the automatic picker found modes; it now refuses."""
    y = np.random.default_rng(0).standard_normal(shape)
    with pytest.raises(ModalIDError, match=r"automatic mode picking \(no bands\) needs at "
                                           r"least 2 channels.*cannot be told from noise"):
        identify_modes(y, FS)
    from trussnb.method.modal_id import svd_spectrum

    spec = svd_spectrum(y, FS)
    with pytest.raises(ModalIDError, match="at least 2 channels"):
        identify_modes(None, FS, spectrum=spec)


def test_one_channel_with_a_band_is_identified():
    """A band says where the mode is: on one channel its frequency is found, within a line."""
    case = ModalCase(np.array([7.3]), np.array([0.012]), np.ones((1, 1)), np.ones(1), 0.05)
    y = modal_record(case, FS, 30_000, seed=4, burn_in=2000)
    m = identify_modes(y, FS, [(5.0, 10.0)], nperseg=NPERSEG)
    assert len(m) == 1 and abs(m[0].frequency_efdd - 7.3) <= DF

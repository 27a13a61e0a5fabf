"""The parametric bootstrap of the identified modes (issue 18, item 1) on records with
known modes.

The records come from :func:`trussnb.synth.oma_records.modal_record` — modal
responses integrated exactly under white forces at 8 steps per sample, stationary,
plus white noise — not from the bootstrap's own AR(2) simulator. Over 200 seeds the
nominal 90 % interval of each mode's frequency must cover the exact value at a rate a
two-sided binomial test at 5 % does not reject, and the standard error must match
the estimates' actual scatter over the seeds.
"""
import warnings

import numpy as np
import pytest
from scipy import stats

from trussnb.method.modal_basics import ModalIDError
from trussnb.method.modal_id import identify_modes
from trussnb.method.uncertainty import bootstrap_modes, record_model, simulate_records
from trussnb.synth.oma_records import ModalCase, modal_record

FS, N, NPERSEG = 100.0, 1024, 256
X = np.linspace(0.1, 0.9, 4)
CASE = ModalCase(np.array([6.0, 19.0]), np.array([0.015, 0.02]),
                 np.array([np.sin(np.pi * X), np.sin(2 * np.pi * X)]), np.array([1.0, 3.0]),
                 0.05)
BANDS = [(4.0, 9.0), (15.0, 24.0)]
REFS = [s / np.linalg.norm(s) for s in CASE.shapes]
#: The false-alarm rate tested (the pipeline's detection.alpha).
ALPHA = 0.05


def _identify(y):
    return identify_modes(y, FS, BANDS, nperseg=NPERSEG, reference_shapes=REFS)


def _record(seed):
    return modal_record(CASE, FS, N, seed=seed, burn_in=1500)


@pytest.fixture(scope="module")
def runs():
    out = []
    for seed in range(200):
        y = _record(50_000 + seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = _identify(y)
            u, smp = bootstrap_modes(y, FS, m, _identify, n_boot=30, level=0.9, nperseg=NPERSEG,
                                     seed=seed, return_samples=True)
        out.append((m, u, smp))
    return out


def _mode_set(m, smp):
    from trussnb.method.detection import ModeSet

    shapes = np.array([e.shape / np.linalg.norm(e.shape) for e in m])
    return ModeSet(np.array([e.frequency_efdd for e in m]), shapes, smp["frequency"],
                   smp["shape"])


@pytest.mark.slow
def test_the_90_percent_frequency_interval_covers_the_exact_value(runs):
    for k, f_true in enumerate(CASE.frequencies):
        hits = sum(u[k].frequency_ci[0] <= f_true <= u[k].frequency_ci[1] for _, u, _ in runs)
        p = stats.binomtest(hits, len(runs), 0.90).pvalue
        assert p > 0.05, (k, hits / len(runs), p)


@pytest.mark.slow
def test_the_standard_error_is_the_estimates_scatter(runs):
    for k in range(2):
        est = np.array([m[k].frequency_efdd for m, _, _ in runs])
        se = np.array([u[k].frequency_se for _, u, _ in runs])
        ratio = np.median(se) / est.std(ddof=1)
        assert 0.75 < ratio < 1.33, (k, ratio)
        # and it is not the textbook √(ζ/(2π f T)) alone (the estimator's own scatter)
        assert np.all(np.isfinite(se)) and np.all(se > 0)


def test_the_fitted_model_has_the_records_levels():
    """The model fitted to one long record: each modal coordinate's std and the noise
    level against the ones the record was made with."""
    n = 20_000
    y = modal_record(CASE, FS, n, seed=3, burn_in=1500)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = identify_modes(y, FS, BANDS, nperseg=NPERSEG, reference_shapes=REFS)
    model = record_model(y, FS, m, nperseg=NPERSEG)
    # the exact modal std: white force of std s at rate FS·8 through the oscillator
    q = modal_record(ModalCase(CASE.frequencies, CASE.damping, np.eye(2), CASE.force_std, 0.0),
                     FS, n, seed=3, burn_in=1500)
    # the record's shapes are not unit norm: modal std scales by their norms
    exact = q.std(axis=0) * np.linalg.norm(CASE.shapes, axis=1)
    np.testing.assert_allclose(model.modal_std, exact, rtol=0.15)
    noise = CASE.noise * (q @ CASE.shapes).std()
    np.testing.assert_allclose(model.noise_std, noise, rtol=0.25)
    sims = simulate_records(model, 3, seed=1)
    assert sims.shape == (3, n, 4)
    np.testing.assert_allclose(sims.std(axis=(0, 1)), y.std(axis=0), rtol=0.15)


def test_bad_requests_are_refused():
    y = _record(1)
    m = _identify(y)
    with pytest.raises(ModalIDError, match="at least 10"):
        bootstrap_modes(y, FS, m, _identify, n_boot=5, level=0.9, nperseg=NPERSEG)
    with pytest.raises(ModalIDError, match="no mode"):
        bootstrap_modes(y, FS, [], _identify, n_boot=30, level=0.9, nperseg=NPERSEG)
    with pytest.raises(ModalIDError, match="level"):
        bootstrap_modes(y, FS, m, _identify, n_boot=30, level=1.5, nperseg=NPERSEG)


@pytest.mark.slow
def test_the_change_test_keeps_its_false_alarm_rate(runs):
    """100 pairs of independent undamaged records: the one-sided Šidák test of
    frequencies and MAC deficits at 5 % must not alarm significantly more often."""
    from trussnb.method.detection import detect_change

    alarms = 0
    for a, b in zip(runs[0::2], runs[1::2]):
        alarms += detect_change(_mode_set(a[0], a[2]), _mode_set(b[0], b[2]), alpha=ALPHA).detected
    # P(X >= alarms | n = 100, p = 0.05) must not be below 1 %
    assert stats.binom.sf(alarms - 1, 100, ALPHA) > 0.01, alarms


@pytest.mark.slow
def test_the_change_test_sees_a_frequency_fall_of_four_standard_errors(runs):
    """The first mode 4 σ_δ lower (σ_δ from the undamaged pairs' own bootstraps): a
    one-sided z of 4 against a Šidák threshold of 2.6 (four p-values at 5 %) is
    detected with probability Φ(1.4) ≈ 0.92; at least 80 of 100 records."""
    from trussnb.method.detection import detect_change, relative_change

    se = np.median([relative_change(_mode_set(a[0], a[2]), _mode_set(b[0], b[2]))[1][0]
                    for a, b in zip(runs[0::2], runs[1::2])])
    low = ModalCase(CASE.frequencies * np.array([1 - 4 * se, 1.0]), CASE.damping,
                    CASE.shapes, CASE.force_std, CASE.noise)
    hits = 0
    for k, (m, _, smp) in enumerate(runs[:100]):
        y = modal_record(low, FS, N, seed=90_000 + k, burn_in=1500)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            md = _identify(y)
            _, sd = bootstrap_modes(y, FS, md, _identify, n_boot=30, level=0.9, nperseg=NPERSEG,
                                    seed=k, return_samples=True)
        hits += detect_change(_mode_set(m, smp), _mode_set(md, sd), alpha=ALPHA).detected
    assert hits >= 80, hits

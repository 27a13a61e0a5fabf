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
            u = bootstrap_modes(y, FS, m, _identify, n_boot=30, nperseg=NPERSEG, seed=seed)
        out.append((m, u))
    return out


def test_the_90_percent_frequency_interval_covers_the_exact_value(runs):
    for k, f_true in enumerate(CASE.frequencies):
        hits = sum(u[k].frequency_ci[0] <= f_true <= u[k].frequency_ci[1] for _, u in runs)
        p = stats.binomtest(hits, len(runs), 0.90).pvalue
        assert p > 0.05, (k, hits / len(runs), p)


def test_the_standard_error_is_the_estimates_scatter(runs):
    for k in range(2):
        est = np.array([m[k].frequency_efdd for m, _ in runs])
        se = np.array([u[k].frequency_se for _, u in runs])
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
        bootstrap_modes(y, FS, m, _identify, n_boot=5)
    with pytest.raises(ModalIDError, match="no mode"):
        bootstrap_modes(y, FS, [], _identify)
    with pytest.raises(ModalIDError, match="level"):
        bootstrap_modes(y, FS, m, _identify, level=1.5)

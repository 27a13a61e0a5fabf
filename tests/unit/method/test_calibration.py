"""DLT calibration, inverse projection (Eq. 2–4), Eq. 5 and its GA."""
import numpy as np
import pytest

from trussnb.method.calibration import CalibrationError, backprojection_error, dlt
from trussnb.synth.camera import look_at
from trussnb.method.refine import eq5_objective, refine_points


def _camera(yaw=0.3, pitch=0.12):
    target = np.array([2.5, 0.2, 0.2])
    d = np.array([np.sin(yaw) * np.cos(pitch), -np.cos(yaw) * np.cos(pitch), np.sin(pitch)])
    R, T = look_at(target + 4.0 * d, target, roll_deg=0.7)
    K = np.array([[2000.0, 0, 955.0], [0, 2000.0, 545.0], [0, 0, 1]])
    return K @ np.c_[R, T]


def _points():
    """Truss-like nodes on two depth levels, y = 0 and y = 0.3937."""
    xs = np.arange(3, 11) * 0.3937
    pts = [(x, y, z) for x in xs[::2] for y in (0.0, 0.3937) for z in (0.0, 0.4)]
    return np.array(pts, float)


def _project(P, X):
    h = np.c_[X, np.ones(len(X))] @ P.T
    return h[:, :2] / h[:, 2:], h[:, 2]


def test_dlt_recovers_projection_matrix_and_inverse_projection():
    P = _camera()
    X = _points()
    uv, w = _project(P, X)
    cal = dlt(uv, X)
    Q = cal.projection_matrix
    scale = (Q.ravel() @ P.ravel()) / (P.ravel() @ P.ravel())
    np.testing.assert_allclose(Q, scale * P, atol=1e-8 * np.abs(P).max() * abs(scale))
    # w is the depth: third row normalised
    np.testing.assert_allclose(np.linalg.norm(Q[2, :3]), 1.0)
    wq = cal.projective_depth(X)
    # S⁻¹ (w u, w v, w, 1) returns the 3-D point
    back = cal.back_project(uv, wq)
    np.testing.assert_allclose(back, X, atol=1e-9)
    h = np.c_[wq * uv[:, 0], wq * uv[:, 1], wq, np.ones(len(X))] @ cal.S_inv.T
    np.testing.assert_allclose(h[:, :3], X, atol=1e-9)
    np.testing.assert_allclose(h[:, 3], 1.0, atol=1e-12)
    assert np.all(wq > 3.0)  # in front, metres


def test_reprojection_error_is_of_the_order_of_the_pixel_noise():
    P = _camera()
    X = _points()
    uv, _ = _project(P, X)
    rng = np.random.default_rng(3)
    for sigma in (0.5, 2.0):
        ms = []
        for _ in range(40):
            noisy = uv + rng.normal(0, sigma, uv.shape)
            cal = dlt(noisy, X)
            ms.append(np.mean(cal.reprojection_error(noisy, X) ** 2))
        # least squares absorbs 11 of the 2n = 32 measurements: E[rms²] = 2σ²·21/32
        # per point (two coordinates); 40 trials pin the mean to about ±8 %
        assert np.mean(ms) == pytest.approx(2 * sigma**2 * 21 / 32, rel=0.2)


def test_eq5_zero_for_exact_correspondences_and_positive_with_noise():
    P = _camera()
    X = _points()
    uv, _ = _project(P, X)
    assert eq5_objective(uv, X) < 1e-12
    noisy = uv + np.random.default_rng(0).normal(0, 1.0, uv.shape)
    # ~1 px at ~4 m with f = 2000 px is ~2 mm
    assert 2e-4 < eq5_objective(noisy, X) < 5e-3
    assert backprojection_error(noisy, X).shape == (len(X),)


def test_ga_lowers_eq5_stays_in_bounds_and_is_reproducible():
    P = _camera()
    X = _points()
    uv, _ = _project(P, X)
    picked = uv + np.random.default_rng(1).normal(0, 2.0, uv.shape)
    kw = dict(pop_size=30, n_gen=15, crossover_prob=0.8, bound_px=4.0, seed=7, progress=False)
    a = refine_points(picked, X, **kw)
    b = refine_points(picked, X, **kw)
    assert np.array_equal(a.uv, b.uv)
    assert a.final < 0.7 * a.initial
    assert a.initial == pytest.approx(eq5_objective(picked, X))
    assert a.final == pytest.approx(eq5_objective(a.uv, X))
    assert np.all(np.abs(a.offset) <= 4.0 + 1e-12)
    assert np.all(np.diff(a.history) <= 1e-15)  # elitist: the best never gets worse
    c = refine_points(picked, X, **{**kw, "seed": 8})
    assert not np.array_equal(a.uv, c.uv)


@pytest.mark.parametrize("make, message", [
    (lambda uv, X: (uv[:5], X[:5]), "at least 6"),
    (lambda uv, X: (uv[X[:, 1] == 0], X[X[:, 1] == 0]), "one plane"),
    (lambda uv, X: (np.r_[uv, uv[:1]], np.r_[X, X[:1]]), "duplicate"),
    (lambda uv, X: (np.where(np.arange(len(uv))[:, None] == 2, np.nan, uv), X), "NaN"),
    (lambda uv, X: (uv + [2500, 0], X), "outside"),
    (lambda uv, X: (uv, X[:-1]), "pixel points but"),
])
def test_bad_input_is_a_clear_error(make, message):
    P = _camera()
    X = _points()
    uv, _ = _project(P, X)
    bad_uv, bad_X = make(uv, X)
    with pytest.raises(CalibrationError, match=message):
        dlt(bad_uv, bad_X, image_size=(1920, 1080))

"""Plane-constrained back-projection and modal expansion (trussnb.method.expansion)."""
import numpy as np
import pytest

from trussnb.method import expansion as ex
from trussnb.method.conversion import correction_factors
from trussnb.model.prior import nominal_mode_shapes
from trussnb.method.calibration import dlt
from trussnb.method.conversion import inv_displacement
from trussnb.model.structure import build_truss

from tests.helpers.synthetic_camera import calibration_points, camera_matrix, project

TRUSS = build_truss()
SENSORS = np.array(TRUSS.sensor_nodes)
X0 = TRUSS.xyz[SENSORS - 1]


def _cam(yaw=0.4, pitch=0.15, dist=4.0):
    return camera_matrix(yaw, pitch, dist)


_proj = project


def _calibrated(P):
    X = calibration_points(TRUSS)[1]
    return dlt(_proj(P, X), X)


@pytest.fixture(scope="module")
def modes():
    return nominal_mode_shapes(SENSORS, 8)


def _modal_motion(phi, n=120, amp=2e-4, seed=0):
    """Random modal coordinates → (time, node, 3) motion [m] from rest, and q."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 120
    f = rng.uniform(3, 20, phi.shape[2])
    q = np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6, phi.shape[2]))
    q -= q[:1]
    u = np.einsum("njk,tk->tnj", phi, q)
    return u * amp / np.abs(u).max(), q


def test_pixel_jacobian_matches_finite_differences():
    P = _cam()
    J = ex.pixel_jacobian(P, X0)
    h = 1e-6
    for j in range(3):
        dX = np.zeros(3)
        dX[j] = h
        fd = (_proj(P, X0 + dX) - _proj(P, X0 - dX)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], fd, rtol=1e-6, atol=1e-6)


def test_plane_constrained_is_exact_for_in_plane_motion_where_eq4_is_not():
    P = _cam(yaw=0.4, pitch=0.2)
    cal = _calibrated(P)
    t = np.arange(100) / 120
    motion = np.zeros((100, len(X0), 3))
    motion[..., 0] = 1e-3 * np.sin(2 * np.pi * 2 * t)[:, None]
    motion[..., 2] = 2e-3 * np.cos(2 * np.pi * 3 * t)[:, None] * np.sin(np.pi * X0[:, 0] / 5.5)
    motion -= motion[:1]
    uv = _proj(P, X0[None] + motion)
    d_px = uv - uv[:1]
    pc = ex.plane_displacement(cal, uv[0], d_px)
    np.testing.assert_allclose(pc, motion, atol=1e-9)
    inv = inv_displacement(cal, uv[0], X0, d_px)   # Eq. 4: constant projective depth
    assert np.abs(inv[..., 0] - motion[..., 0]).max() > 0.05 * np.abs(motion[..., 0]).max()
    assert np.abs(inv[..., 1]).max() > 1e-5          # it even invents out-of-plane motion


def test_plane_back_project_lands_on_the_plane_and_on_the_ray():
    P = _cam()
    X = np.array([[1.0, 0.25, 0.3], [2.0, -0.1, 0.1]])
    uv = _proj(P, X)
    np.testing.assert_allclose(ex.plane_back_project(P, uv, X[:, 1]), X, atol=1e-12)


def test_expansion_recovers_3d_modal_motion_exactly(modes):
    phi, freq = modes
    assert np.all(np.diff(freq) >= 0)
    assert np.abs(phi[8:, 1, :]).max() > 0.3 * np.abs(phi).max()  # lateral modes in the set
    P = _cam(yaw=-0.35, pitch=0.12)
    cal = _calibrated(P)
    u, _ = _modal_motion(phi)
    uv = _proj(P, X0[None] + u)
    d_px = uv - uv[:1]
    mx = ex.modal_expansion(cal, X0, d_px, phi)
    amp = np.abs(u).max()
    # linearisation error only (|u| / depth ~ 5e-5 relative)
    np.testing.assert_allclose(mx.displacement, u, atol=2e-3 * amp)
    assert mx.residual_px.max() < 1e-3
    # a single camera per node cannot: PC reads the lateral motion as in-plane
    pc = ex.plane_displacement(cal, uv[0], d_px)
    e_pc = np.abs(pc[..., [0, 2]] - u[..., [0, 2]]).max()
    e_mx = np.abs(mx.displacement[..., [0, 2]] - u[..., [0, 2]]).max()
    assert e_pc > 0.05 * amp and e_mx < e_pc / 20
    # MX-PC with the expansion's y: x, z from each node's own pixels, also exact
    v = ex.expansion_displacement(cal, uv[0], X0, d_px, phi, in_plane="pixels")
    np.testing.assert_allclose(v, u, atol=2e-3 * amp)


def test_expansion_with_missing_sensors(modes):
    phi, _ = modes
    P = _cam(yaw=0.3)
    cal = _calibrated(P)
    u, _ = _modal_motion(phi, seed=1)
    uv = _proj(P, X0[None] + u)
    d_px = uv - uv[:1]
    d_px[:, 3] = np.nan          # a sensor lost for the whole record
    d_px[10:20, 12] = np.nan     # another for a few frames
    mx = ex.modal_expansion(cal, X0, d_px, phi)
    np.testing.assert_allclose(mx.displacement, u, atol=2e-3 * np.abs(u).max())
    out = ex.expansion_displacement(cal, uv[0], X0, d_px, phi)
    assert np.isnan(out[:, 3]).all() and np.isnan(out[10:20, 12]).all()
    assert np.isfinite(out[:, 0]).all()


def test_factors_are_recovered_and_ridge_shrinks(modes):
    phi, _ = modes
    P = _cam()
    cal = _calibrated(P)
    u, _ = _modal_motion(phi, seed=2)
    uv = _proj(P, X0[None] + u)
    d_px = uv - uv[:1]
    s = np.array([1.05, 0.9, 0.97])
    c = ex.fit_expansion_factors(cal, uv[0], X0, d_px, phi, u * s)
    np.testing.assert_allclose(c, s, rtol=5e-3)
    # MX-PC: x, z factors on the corrected output (y left true, so that the
    # reference stays consistent with the pixels)
    s2 = s * [1, 0, 1] + [0, 1, 0]
    c2 = ex.fit_expansion_factors(cal, uv[0], X0, d_px, phi, u * s2, in_plane="pixels")
    np.testing.assert_allclose(c2, s2, rtol=5e-3)
    plain = ex.modal_expansion(cal, X0, d_px, phi).q
    shrunk = ex.modal_expansion(cal, X0, d_px, phi, ridge=0.3).q
    assert np.linalg.norm(shrunk) < 0.9 * np.linalg.norm(plain)


def test_bad_input_is_refused(modes):
    phi, _ = modes
    P = _cam()
    d = np.zeros((5, 16, 2))
    with pytest.raises(ValueError, match="3×4"):
        ex.pixel_jacobian(np.eye(3), X0)
    with pytest.raises(ValueError, match="xyz"):
        ex.pixel_jacobian(P, X0[:, :2])
    with pytest.raises(ValueError, match="d_px"):
        ex.modal_expansion(P, X0, d[:, :4], phi)
    with pytest.raises(ValueError, match="phi"):
        ex.modal_expansion(P, X0, d, phi[:4])
    with pytest.raises(ValueError, match="K ≤"):
        ex.modal_expansion(P, X0, d, np.ones((16, 3, 33)))
    z = phi.copy()
    z[..., 0] = 0
    with pytest.raises(ValueError, match="zero"):
        ex.modal_expansion(P, X0, d, z)
    with pytest.raises(ValueError, match="ridge"):
        ex.modal_expansion(P, X0, d, phi, ridge=-1)
    with pytest.raises(ValueError, match="in_plane"):
        ex.expansion_displacement(P, np.zeros((16, 2)), X0, d, phi, in_plane="both")
    with pytest.raises(ValueError, match="factors"):
        ex.expansion_displacement(P, np.zeros((16, 2)), X0, d, phi, factors=(1, 0, 1))
    with pytest.raises(ValueError, match="uv0"):
        ex.plane_displacement(P, np.zeros((16, 3)), d)
    with pytest.raises(ValueError, match="n_modes"):
        nominal_mode_shapes(SENSORS, 0)
    with pytest.raises(ValueError, match="y_est"):
        ex.out_of_plane_corrected(P, np.zeros((16, 2)), d, np.zeros((5, 3)))
    with pytest.raises(ValueError, match="no motion"):
        correction_factors(np.zeros((5, 16, 3)), np.ones((5, 16, 3)))
    # a camera whose image rows do not depend on X or Z sees the plane Y = 0 edge-on
    with pytest.raises(ValueError, match="parallel"):
        ex.plane_back_project(np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 1.0, 0, 5]]),
                              np.array([[0.0, 1.0]]))

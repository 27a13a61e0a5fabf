"""Pixels to metres: INV, depth interpolation, the Eq. 10 GA, TR."""
import numpy as np
import pytest

from trussnb.method.calibration import dlt
from trussnb.method.conversion import (depth_interpolated_calibration, eq10_objective, error_std,
                                homography_tr, inv_displacement, optimise_inverse_projection,
                                correction_factors, tr_displacement)
from trussnb.model.structure import DEPTH_BARS, build_truss

from tests.helpers.synthetic_camera import calibration_points, camera_matrix, project


def _cam(yaw=0.0, pitch=0.0, dist=4.0):
    return camera_matrix(yaw, pitch, dist)


_proj = project
_point_set = calibration_points


def test_inv_returns_true_in_plane_motion_for_a_fronto_parallel_view():
    truss = build_truss()
    P = _cam()
    nodes, X = _point_set(truss)
    cal = dlt(_proj(P, X), X)
    X0 = truss.xyz[truss.node("bottom", "near", 6) - 1][None]
    t = np.linspace(0, 1, 50)
    motion = np.zeros((50, 1, 3))
    motion[:, 0, 0] = 1e-3 * np.sin(2 * np.pi * 2 * t)
    motion[:, 0, 2] = 2e-3 * np.cos(2 * np.pi * 3 * t)
    uv = _proj(P, X0[None] + motion)
    d_px = uv - uv[:1]
    est = inv_displacement(cal, uv[0], X0, d_px)
    np.testing.assert_allclose(est, motion - motion[:1], atol=1e-9)


def test_n_int_2_equals_plain_dlt_and_more_points_change_it():
    truss = build_truss()
    P = _cam(0.3, 0.1)
    nodes, X = _point_set(truss)
    uv = _proj(P, X) + np.random.default_rng(0).normal(0, 0.5, (len(X), 2))
    plain = dlt(uv, X).projection_matrix
    two = depth_interpolated_calibration(uv, X, nodes, n_int=2, bars=DEPTH_BARS).projection_matrix
    np.testing.assert_allclose(two, plain, atol=1e-12 * np.abs(plain).max())
    many = depth_interpolated_calibration(uv, X, nodes, n_int=500, bars=DEPTH_BARS).projection_matrix
    assert np.abs(many - plain).max() > 1e-6 * np.abs(plain).max()
    # scaling the nominal coordinates by the true factors of a scaled scene
    s = (0.97, 1.05, 1.02)
    uv_s = _proj(P, X * s)
    cal = depth_interpolated_calibration(uv_s, X, nodes, scale=s, n_int=2,
                                         bars=DEPTH_BARS)
    np.testing.assert_allclose(cal.project(X * s)[0], uv_s, atol=1e-8)


def _scaled_scene(seed=0):
    """As built = nominal × s; sensors move; the camera sees the as-built truss."""
    s = np.array([0.99, 0.93, 1.05])
    nominal = build_truss()
    P = _cam(0.35, 0.12)
    nodes, X = _point_set(nominal)
    rng = np.random.default_rng(seed)
    cal_uv = _proj(P, X * s) + rng.normal(0, 0.3, (len(X), 2))
    sens = np.array([nominal.node("bottom", "near", k) for k in (3, 5, 7, 9)]
                    + [nominal.node("top", "near", k) for k in (3, 5, 7, 9)])
    X0 = nominal.xyz[sens - 1]
    t = np.arange(200) / 120
    ref = np.zeros((200, len(sens), 3))
    ref[:, :, 2] = 1e-3 * np.sin(2 * np.pi * 8 * t)[:, None] * np.sin(np.pi * X0[:, 0] / 5.5)
    ref[:, :, 0] = 2e-4 * np.cos(2 * np.pi * 8 * t)[:, None]
    uv = _proj(P, (X0 * s)[None] + ref)
    return dict(cal_uv=cal_uv, X=X, nodes=nodes, uv0=uv[0], X0=X0, d_px=uv - uv[:1], ref=ref,
                s=s)


def test_ga_lowers_eq10_within_bounds_and_integer():
    sc = _scaled_scene()
    opt = optimise_inverse_projection(sc["cal_uv"], sc["X"], sc["nodes"], sc["uv0"], sc["X0"],
                                      sc["d_px"], sc["ref"], pop_size=16, n_gen=12, seed=3,
                                      n_int_max=400, progress=False, bars=DEPTH_BARS)
    assert opt.final < 0.8 * opt.initial
    assert all(0.5 <= v <= 1.5 for v in opt.scale)
    assert isinstance(opt.n_int, int) and 2 <= opt.n_int <= 400
    assert np.all(np.diff(opt.history) <= 1e-18)
    cal = depth_interpolated_calibration(sc["cal_uv"], sc["X"], sc["nodes"], scale=opt.scale,
                                         n_int=opt.n_int, bars=DEPTH_BARS)
    assert eq10_objective(cal, sc["uv0"], sc["X0"], sc["d_px"], sc["ref"], opt.scale) == \
        pytest.approx(opt.final, rel=1e-9)


def test_tr_on_a_fronto_parallel_view_returns_the_known_scale():
    truss = build_truss()
    P = _cam(dist=4.0)
    near = [truss.node(c, "near", s) for c in ("bottom", "top") for s in range(3, 11)]
    X = truss.xyz[np.array(near) - 1]
    uv = _proj(P, X)
    H, factor = homography_tr(uv, X[:, [0, 2]], 7 * 0.3937)
    # metres per pixel of the original image at the truss plane: depth / f
    # (the rectified view keeps that scale for a fronto-parallel camera)
    assert factor * np.linalg.norm(H[:2, :2] @ [1.0, 0.0]) / H[2, 2] == pytest.approx(
        4.0 / 2000.0, rel=1e-6)
    motion = np.zeros((20, 1, 3))
    motion[:, 0, 2] = np.linspace(0, 2e-3, 20)
    X0 = truss.xyz[truss.node("bottom", "near", 7) - 1][None]
    uvm = _proj(P, X0[None] + motion)
    est = tr_displacement(H, factor, uvm[0], uvm - uvm[:1])
    np.testing.assert_allclose(est, motion, atol=1e-9)
    # OPTTR's correction: one factor over x and z together
    np.testing.assert_allclose(correction_factors(0.5 * est, motion, joint=True), [2.0, 1.0, 2.0])


def test_error_measure_is_mean_std_of_x_and_z():
    rng = np.random.default_rng(1)
    true = rng.normal(size=(100, 4, 3))
    est = true.copy()
    est[:, :, 0] += 0.1 * rng.normal(size=(100, 4)) + 5.0   # offsets do not count
    est[:, :, 1] += 9.0 * rng.normal(size=(100, 4))         # y is not evaluated
    e, per = error_std(est, true)
    np.testing.assert_allclose(per[:, 1], 0.0, atol=1e-12)
    assert e == pytest.approx(np.mean(np.std(est[:, :, 0] - true[:, :, 0], axis=0)) / 2)


def test_the_reference_clock_offset_of_a_known_shift_is_found_to_one_sample():
    from trussnb.method.conversion import align_reference, reference_clock_offset

    fs, n = 120.0, 600
    rng = np.random.default_rng(4)
    t = np.arange(n) / fs
    modes = np.sin(2 * np.pi * 8.0 * t)[:, None] * rng.normal(size=16) \
        + 0.3 * np.sin(2 * np.pi * 27.0 * t + 1)[:, None] * rng.normal(size=16)
    true = np.zeros((n, 16, 3))
    true[..., 2] = 1e-3 * modes
    true[..., 0] = 2e-4 * modes[:, ::-1]
    est = true + rng.normal(0, 5e-5, true.shape)          # the video's noisy estimate
    for lag in (0, 1, 4, -7):
        ref = np.full_like(true, np.nan)                  # a sensor late by `lag` samples
        if lag >= 0:
            ref[lag:] = true[:n - lag]
        else:
            ref[:lag] = true[-lag:]
        ref[..., 1] = np.nan                              # it does not measure y
        off, c = reference_clock_offset(est, ref, fs)
        assert off * fs == lag and c > 0.9
        back = align_reference(ref, fs, off)
        ok = np.isfinite(back[..., [0, 2]])
        np.testing.assert_allclose(back[..., [0, 2]][ok], true[..., [0, 2]][ok], atol=1e-15)
    same = align_reference(true, fs, 0.0)
    assert np.array_equal(same, true)                     # the exact reference: unchanged


def test_the_tracking_floor_is_white_pixel_noise_through_the_metres_per_pixel():
    """A known camera (2000 px focal length, fronto-parallel at 4 m) and a known white
    tracking error: the floor is σ × (depth / f) per axis (the pinhole's metres per
    pixel), within 2 % of the sampled σ; and INV's actual error of that noisy record
    is the floor (it is the one-point conversion the floor describes)."""
    from trussnb.method.conversion import pixel_to_metre_jacobian, tracking_floor

    truss = build_truss()
    P = _cam()
    nodes, X = _point_set(truss)
    cal = dlt(_proj(P, X), X)
    sensors = truss.xyz[truss.sensor_nodes - 1]          # near and far plane, 16 points
    depth = sensors[:, 1] + 4.0                          # camera at y = -4 m, looking along +y
    rng = np.random.default_rng(7)
    sigma = np.array([0.05, 0.08])                       # px, u and v
    noise = rng.normal(size=(6000, len(sensors), 2)) * sigma
    measured = noise.std(axis=0)
    figure, per = tracking_floor(cal, sensors, measured)
    expected = measured * (depth / 2000.0)[:, None]      # x with u, z with v [m]
    np.testing.assert_allclose(per, expected, rtol=0.02)
    assert figure == pytest.approx(float(expected.mean()), rel=0.02)
    # metres per pixel per point, against the pinhole's depth / f
    J = pixel_to_metre_jacobian(cal, sensors)
    np.testing.assert_allclose(np.abs(J[:, 0, 0]), depth / 2000.0, rtol=1e-3)
    # the INV conversion of the noisy (motionless) record has exactly that error
    uv0 = _proj(P, sensors)
    est = inv_displacement(cal, uv0, sensors, noise)
    err, _ = error_std(est, np.zeros_like(est))
    assert err == pytest.approx(figure, rel=0.02)
    # a point without a measurement is left out, not NaN for the case
    measured[3] = np.nan
    assert np.isfinite(tracking_floor(cal, sensors, measured)[0])

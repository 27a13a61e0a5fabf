"""Target-free lens distortion, fitted jointly with the DLT (issue 16, item 2b)."""
import cv2
import numpy as np
import pytest

from trussnb.method.distortion import distort, fit_distortion, undistort_points

TRUE = np.array([-0.15, 0.05, 1e-3, -5e-4])        # an action camera's order of magnitude
K = np.array([[1100.0, 0, 955.0], [0, 1100.0, 545.0], [0, 0, 1]])


def _scene(n_x=12, n_z=5, spread=1.0, seed=0):
    """Control points on two depth levels (y = 0 and 0.3937 m), and a camera 3 m away."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(-1.6, 1.6, n_x) * spread
    zs = np.linspace(-0.45, 0.45, n_z) * spread
    X = np.array([[x, y, z] for y in (0.0, 0.3937) for x in xs for z in zs])
    X += rng.normal(0, 0.01, X.shape) * [1, 0, 1]
    rvec = np.array([np.pi / 2 + 0.08, 0.1, 0.05])  # looking along +y, a little yawed
    tvec = np.array([0.05, -0.02, 3.0])
    ideal, _ = cv2.projectPoints(X, rvec, tvec, K, None)
    return X, ideal.reshape(-1, 2)


def test_known_distortion_is_recovered_from_control_points():
    X, ideal = _scene()
    uv = distort(ideal, K[0, 0], K[0, 2], K[1, 2], TRUE)
    assert np.abs(uv - ideal).max() > 20                   # a strong lens: tens of px
    cal = fit_distortion(uv, X)
    np.testing.assert_allclose(cal.coeffs, TRUE, rtol=1e-4, atol=1e-7)
    assert cal.rms_px < 1e-6 < cal.rms_dlt_px
    # with 0.2 px click noise: k1 within 5 %, and its standard error says so
    noisy = uv + np.random.default_rng(1).normal(0, 0.2, uv.shape)
    cal = fit_distortion(noisy, X)
    assert abs(cal.coeffs[0] / TRUE[0] - 1) < 0.05
    assert cal.k1_determined and cal.stderr[0] < 0.02 * abs(TRUE[0])
    assert abs(cal.coeffs[0] - TRUE[0]) < 4 * cal.stderr[0]
    # undistorting the observed points gives back the ideal ones
    back = undistort_points(noisy, cal)
    assert np.sqrt(np.mean((back - ideal) ** 2)) < 0.3


def test_clustered_control_points_say_that_k1_is_not_determined():
    X, ideal = _scene(n_x=4, n_z=3, spread=0.08)          # a small patch near the centre
    uv = distort(ideal, K[0, 0], K[0, 2], K[1, 2], TRUE)
    noisy = uv + np.random.default_rng(2).normal(0, 0.2, uv.shape)
    cal = fit_distortion(noisy, X)
    assert not cal.k1_determined, (cal.coeffs, cal.stderr)
    assert cal.stderr[0] > 0.1 * abs(TRUE[0])


def test_too_few_points_is_a_clear_error():
    X, ideal = _scene(n_x=2, n_z=2)
    with pytest.raises(ValueError, match="cannot determine the projection"):
        fit_distortion(ideal[:7], X[:7])


def _target(lens, n_views=10, size=(960, 540)):
    from trussnb.synth.site import checkerboard_views, lens_distortion_presets

    W, H = size
    f = 1.08 * W
    K = np.array([[f, 0, W / 2 - 0.5], [0, f, H / 2 - 0.5], [0, 0, 1.0]])
    k = lens_distortion_presets()[lens]["k"]
    return K, k, checkerboard_views(K, k, size, n_views=n_views, seed=3, noise_sigma=1.5)


def test_a_checkerboard_filmed_through_an_action_camera_gives_back_its_lens():
    """OpenCV's calibration of rendered views of a board (the lens applied by the
    renderer's own model, synth.site) recovers k1 within 5 % and the focal length within
    1 % (measured: k1 -0.2585 for -0.26); what matters downstream, the positions it
    makes ideal are a pinhole image: a DLT fits 3-D points seen through the true lens,
    made ideal, to < 0.2 px RMS (measured 0.115 at 960 x 540), against > 2.5 px as seen
    (the lens left in)."""
    from trussnb.method.calibration import dlt
    from trussnb.method.distortion import calibrate_lens, distort_pixels, undistort_pixels
    from trussnb.synth.field_render import distort_pixels as true_distort

    K, k, views = _target("action")
    lens = calibrate_lens(views)
    assert lens.n_views >= 8 and lens.rms_px < 0.3
    assert lens.coeffs[0] == pytest.approx(k[0], rel=0.05)
    assert lens.K[0, 0] == pytest.approx(K[0, 0], rel=0.01)
    rng = np.random.default_rng(5)
    xyz = np.c_[rng.uniform(-0.4, 0.4, 60), rng.uniform(-0.22, 0.22, 60),
                rng.uniform(0.9, 1.3, 60)]
    xyz[:, :2] *= xyz[:, 2:]                          # spread over the whole frame
    ideal_true = (xyz[:, :2] / xyz[:, 2:]) * K[0, 0] + K[[0, 1], [2, 2]]
    seen = true_distort(ideal_true, K, np.asarray(k, float))
    made_ideal = undistort_pixels(seen, lens.K, lens.coeffs)

    def dlt_rms(uv):
        cal = dlt(uv, xyz, check=False)
        return float(np.sqrt(np.mean(cal.reprojection_error(uv, xyz) ** 2)))

    assert dlt_rms(made_ideal) < 0.2, dlt_rms(made_ideal)
    assert dlt_rms(seen) > 2.5                      # measured 3.1
    np.testing.assert_allclose(distort_pixels(made_ideal, lens.K, lens.coeffs), seen, atol=1e-6)


def test_too_few_views_of_the_board_is_a_clear_error():
    from trussnb.method.distortion import LensCalibrationError, calibrate_lens

    _, _, views = _target("standard", n_views=3)
    blank = [np.full((540, 960), 128, np.uint8)] * 4
    with pytest.raises(LensCalibrationError, match=r"found in \d of 7 frames; 6 are needed"):
        calibrate_lens(views + blank)

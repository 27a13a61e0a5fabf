"""Camera and renderer: projection, sub-pixel fidelity, determinism."""
import numpy as np
import pytest
from scipy.signal.windows import hann
from skimage.registration import phase_cross_correlation

from trussnb.synth.camera import Camera, ViewError, camera_from_params, check_view, look_at
from trussnb.io.params import load_params
from trussnb.synth.render import Renderer
from trussnb.model.structure import build_truss


def _fronto_camera(width=480, height=270, distance=1.6):
    """Square-on camera close to mid-span (large tubes, a few joints in view)."""
    target = np.array([2.8, 0.0, 0.2])
    R, T = look_at(target + [0.0, -distance, 0.0], target)
    f = 1.1 * width
    K = np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])
    return Camera(K, R, T, width, height)


def test_projection_matches_a_hand_pinhole():
    cam = _fronto_camera()
    X = np.array([[2.8, 0.0, 0.2], [3.0, 0.0, 0.3]])
    uv, w = cam.project(X)
    f = cam.K[0, 0]
    # camera on −y looking at +y: u grows with x, v grows as z falls
    np.testing.assert_allclose(uv[0], [(480 - 1) / 2, (270 - 1) / 2], atol=1e-9)
    np.testing.assert_allclose(uv[1], [(480 - 1) / 2 + f * 0.2 / 1.6,
                                       (270 - 1) / 2 - f * 0.1 / 1.6], atol=1e-9)
    np.testing.assert_allclose(w, 1.6)
    # rays through the projections pass through the points
    d = cam.rays(uv)
    v = X - cam.center
    np.testing.assert_allclose(np.cross(d, v / np.linalg.norm(v, axis=1)[:, None]), 0,
                               atol=1e-12)


def test_rendered_tube_position_and_width_agree_with_projection():
    """Coverage from two uniform backgrounds: its centroid across a chord is the
    projected axis and its sum the projected diameter (fractions of a pixel)."""
    cam = _fronto_camera()
    truss = build_truss()
    black = Renderer(truss, cam, seed=0, background=0.0, max_motion=1e-3).render_float()
    white = Renderer(truss, cam, seed=0, background=255.0, max_motion=1e-3).render_float()
    alpha = 1.0 - (white - black) / 255.0
    f, depth = cam.K[0, 0], 1.6
    # the near bottom chord of bays 6 and 7, away from the joints and where the
    # bottom bracing (behind) projects more than a tube diameter away
    for x in (6.82, 6.86, 7.14, 7.18):
        X = np.array([x * 0.3937, 0.0, 0.0])
        (u, v), _ = cam.project(X)
        col = int(round(u))
        X_col = X + [(col - u) * depth / f, 0, 0]
        (_, v_col), _ = cam.project(X_col)
        rows = np.arange(int(v_col) - 5, int(v_col) + 7)
        a = alpha[rows, col]
        assert a[0] < 1e-6 and a[-1] < 1e-6
        assert (a * rows).sum() / a.sum() == pytest.approx(v_col, abs=0.05)
        assert a.sum() == pytest.approx(2 * truss.section.outer_radius * f / depth, abs=0.1)


@pytest.mark.parametrize("shift_px", [0.25, 0.1])
def test_subpixel_shift_recovered(shift_px):
    """A known sub-pixel image shift of the structure is recovered by an
    independent measurement (phase correlation, upsampled)."""
    cam = _fronto_camera()
    truss = build_truss()
    r = Renderer(truss, cam, seed=1, background=False, max_motion=2e-3)
    # fronto-parallel camera: a point at depth D moves by δ px for a motion of δ·D/f.
    # Near and far planes (and the cross members between) get the motion of their
    # depth: u = c (y + 1.6), a linearised rigid motion (with its rotations), so the
    # whole rendered structure shifts by the same amount in the image.
    f = cam.K[0, 0]
    depth = truss.xyz[:, 1] + 1.6
    du, dv = shift_px, 0.5 * shift_px
    u = np.zeros((56, 3))
    u[:, 0] = du * depth / f
    u[:, 2] = -dv * depth / f
    rot = np.zeros((56, 3))
    rot[:, 2] = -du / f       # u_x = -θz·y  → θz = −c
    rot[:, 0] = -dv / f       # u_z = θx·y   → θx = c (here c = −dv/f)
    a, b = r.render_float(), r.render_float(u, rot)
    win = (slice(40, 230), slice(60, 420))
    # Hann-windowed, mean-removed crops: no spurious zero-shift peak from the
    # crop's borders (standard practice for sub-pixel phase correlation)
    taper = np.outer(hann(190), hann(360))
    shift, _, _ = phase_cross_correlation((b[win] - 128) * taper, (a[win] - 128) * taper,
                                          upsample_factor=500, normalization=None)
    np.testing.assert_allclose(shift[::-1], [du, dv], atol=0.02)


def test_same_seed_same_frame_and_noise():
    p = load_params("undamaged", "quick")
    cam = camera_from_params(p)
    truss = build_truss()
    a = Renderer(truss, cam, seed=5).render(noise_sigma=1.5, rng=np.random.default_rng(1))
    b = Renderer(truss, cam, seed=5).render(noise_sigma=1.5, rng=np.random.default_rng(1))
    c = Renderer(truss, cam, seed=6).render(noise_sigma=1.5, rng=np.random.default_rng(1))
    assert np.array_equal(a, b)
    assert np.abs(a.astype(int) - c).mean() > 5  # another texture and background


def test_view_check_names_the_case():
    p = load_params("damage03", "quick").replace(**{"camera.distance_m": 1.2})
    with pytest.raises(ViewError, match="damage03"):
        check_view(camera_from_params(p), build_truss(), margin=0.04, case="damage03")

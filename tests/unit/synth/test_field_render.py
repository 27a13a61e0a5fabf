"""The field world's camera effects, each switched on alone, measured on the rendered image.

Each test renders with :class:`trussnb.synth.field_render.SiteRenderer` and
measures what the effect's physics says on the pixels (image registration,
corner detection, intensity profiles), not on the code's own formula.
"""
import cv2
import numpy as np
import pytest
from scipy.stats import theilslopes

from trussnb.model.structure import Truss, build_truss, node_number
from trussnb.synth import site
from trussnb.synth.camera import Camera, look_at
from trussnb.synth.field_render import (SampledMotion, SiteEffects, SiteRenderer, distort_pixels, rotation_matrix)

TRUSS = build_truss()
RATE = 960.0


def _camera(width=480, height=270, distance=1.6, yaw_deg=0.0):
    """Camera near mid-span: large tubes, verticals at s = 6, 7, 8 in view (square-on, or
    turned by ``yaw_deg`` so that the far plane's verticals are not behind the near ones)."""
    target = np.array([2.8, 0.0, 0.2])
    a = np.deg2rad(yaw_deg)
    R, T = look_at(target + distance * np.array([np.sin(a), -np.cos(a), 0.0]), target)
    f = 1.1 * width
    K = np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])
    return Camera(K, R, T, width, height)


def _one_vertical() -> Truss:
    """The truss's near vertical at s = 7 alone: one tube to measure, nothing behind it."""
    b, t = node_number("bottom", "near", 7), node_number("top", "near", 7)
    m = [x for x in TRUSS.members if {x.i, x.j} == {b, t}]
    return Truss(TRUSS.xyz, m, TRUSS.labels, TRUSS.scale)


def _still(n=64):
    z = np.zeros((n, TRUSS.n_nodes, 3))
    return SampledMotion(RATE, z, z.copy())


def _sliding(v_m_per_s: float, n=200):
    """Every node translating along x at a constant speed (a rigid slide)."""
    t = np.arange(n) / RATE
    u = np.zeros((n, TRUSS.n_nodes, 3))
    u[:, :, 0] = v_m_per_s * t[:, None]
    return SampledMotion(RATE, u, np.zeros_like(u))


def test_ego_rotation_moves_static_points_as_the_exact_projection_predicts():
    cam = _camera()
    bg, pts = site.site_background(4 * cam.width, 4 * cam.height, np.random.default_rng(3),
                                   psf_sigma_px=4 * 0.6)
    pts = (pts + 0.5) / 4 - 0.5                    # its static points in the frame's pixels
    omega = np.array([3e-3, -5e-3, 2e-3])   # camera frame [rad]: about 3 px of image motion
    rot = lambda t: np.repeat(omega[None], len(np.atleast_1d(t)), 0)  # noqa: E731
    still = SiteRenderer(TRUSS, cam, seed=1, max_motion=0.02, background=bg,
                         background_scale=4)
    moved = SiteRenderer(TRUSS, cam, seed=1, max_motion=0.02, background=bg,
                         background_scale=4, effects=SiteEffects(ego=rot))
    a, b = still.render_float_at(0.01, _still()), moved.render_float_at(0.01, _still())
    H = cam.K @ rotation_matrix(omega) @ np.linalg.inv(cam.K)   # where a static point goes
    # measured on the images: the homography taking frame a onto frame b (ECC over the
    # whole frame less a border; the truss moves with it too, being seen from the centre)
    warp = np.eye(3, dtype=np.float32)
    mask = np.zeros(a.shape, np.uint8)
    mask[12:-12, 12:-12] = 1
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 500, 1e-10)
    # (both low-passed first: ECC's own bilinear warp would bias sharp edges)
    smooth = lambda img: cv2.GaussianBlur(img.astype(np.float32), (0, 0), 2.0)  # noqa: E731
    _, warp = cv2.findTransformECC(smooth(a), smooth(b), warp, cv2.MOTION_HOMOGRAPHY, crit,
                                   mask, 1)
    to = lambda M, q: (lambda p: p[:, :2] / p[:, 2:])(np.c_[q, np.ones(len(q))] @ M.T)  # noqa
    inside = pts[(pts[:, 0] > 12) & (pts[:, 0] < cam.width - 12) & (pts[:, 1] > 12)
                 & (pts[:, 1] < cam.height - 12)]
    assert len(inside) >= 4
    want, got = to(H, inside) - inside, to(warp.astype(float), inside) - inside
    assert np.linalg.norm(want, axis=1).min() > 2.0   # a real motion, not a rounding
    err = np.linalg.norm(got - want, axis=1)
    # measured 0.017-0.034 px: the image registration's own limit on these frames (the
    # renderer's sample positions themselves are within 0.01 px, checked below)
    assert err.max() < 0.05, err
    ys, xs = np.mgrid[0:4 * cam.height, 0:4 * cam.width].astype(np.float32)
    ramp = SiteRenderer(TRUSS, cam, seed=1, max_motion=0.02, background=xs + 1e-3 * ys,
                        background_scale=4, effects=SiteEffects(ego=rot))
    sampled = ramp._sample_background(omega, 0, cam.height)
    grid = np.stack(np.meshgrid(np.arange(cam.width), np.arange(cam.height)), -1).reshape(-1, 2)
    src = to(np.linalg.inv(H), grid.astype(float))            # where each pixel looks
    want_x = (4 * (src[:, 0] + 0.5) - 0.5).reshape(cam.height, cam.width)
    ok = (want_x > 4) & (want_x < 4 * cam.width - 5)
    assert np.abs(sampled[..., None][..., 0] - 1e-3 * (4 * (src[:, 1] + 0.5) - 0.5).reshape(
        cam.height, cam.width) - want_x)[ok].max() / 4 < 0.01
    # the truss moves with the same homography (a rotation about the centre): its nodes
    X = TRUSS.xyz[[node_number("bottom", "near", 7) - 1]]
    np.testing.assert_allclose(moved.image_points(X, 0.0),
                               (lambda p: p[:, :2] / p[:, 2:])(
                                   np.c_[cam.project(X)[0], [1.0]] @ H.T), atol=1e-9)




def _tube_centroids(img: np.ndarray, rows: np.ndarray, u0: float, half: int = 12) -> np.ndarray:
    """Per row, the intensity centroid [px] of a bright tube on black near column u0."""
    cols = np.arange(int(u0) - half, int(u0) + half + 1)
    out = []
    for r in rows:
        w = np.clip(img[r, cols], 0, None)
        out.append(float(w @ cols / w.sum()))
    return np.array(out)


def _vertical_member_column(cam) -> tuple[float, np.ndarray]:
    """Image column of the near vertical at s = 7 and the rows along its middle."""
    (ub, vb), (ut, vt) = cam.project(np.array([TRUSS.xyz[node_number("bottom", "near", 7) - 1],
                                               TRUSS.xyz[node_number("top", "near", 7) - 1]]))[0]
    rows = np.arange(int(min(vb, vt)) + 25, int(max(vb, vt)) - 25)
    return 0.5 * (ub + ut), rows


def test_rolling_shutter_skew_of_a_moving_vertical_gives_back_the_readout_time():
    cam = _camera()
    v = 0.3                                           # m/s along x
    motion = _sliding(v)
    u0, rows = _vertical_member_column(cam)
    X = TRUSS.xyz[node_number("bottom", "near", 7) - 1]
    speed = (cam.project(X + [v * 0.01, 0, 0])[0][0] - cam.project(X)[0][0]) / 0.01  # px/s
    black = np.zeros((cam.height, cam.width), np.float32)
    one = _one_vertical()
    glob = SiteRenderer(one, cam, seed=1, max_motion=0.03, background=black)
    c0 = _tube_centroids(glob.render_float_at(0.02, motion), rows, u0)
    readout = 0.05
    rs = SiteRenderer(one, cam, seed=1, max_motion=0.03, background=black,
                      effects=SiteEffects(readout_s=readout, rs_bands=cam.height))  # every row
    c = _tube_centroids(rs.render_float_at(0.02, motion), rows, u0)
    # px of skew per row; Theil-Sen: rows where a crossing member enters the window are outliers
    slope = theilslopes(c - c0, rows)[0]
    assert abs(speed) > 50.0
    assert slope * cam.height / speed == pytest.approx(readout, rel=0.03)


def test_exposure_blur_width_of_a_moving_edge_matches_the_exposure_time():
    cam = _camera()
    v = 0.3                                           # m/s along x
    motion = _sliding(v)
    u0, rows = _vertical_member_column(cam)
    one = _one_vertical()
    X = TRUSS.xyz[node_number("bottom", "near", 7) - 1]
    speed = (cam.project(X + [v * 0.01, 0, 0])[0][0] - cam.project(X)[0][0]) / 0.01  # px/s
    black = np.zeros((cam.height, cam.width), np.float32)
    sharp = SiteRenderer(one, cam, seed=1, max_motion=0.05, background=black)
    exposure, n = 0.04, 32
    blur = SiteRenderer(one, cam, seed=1, max_motion=0.05, background=black,
                        effects=SiteEffects(exposure_s=exposure, exposure_samples=n))

    def variance(img):
        """Median over rows of the tube profile's variance [px²], in a window about its centre."""
        out = []
        for r in rows:
            cols = np.arange(int(u0) - 30, int(u0) + 31)
            w = np.clip(img[r, cols], 0, None)
            m = w @ cols / w.sum()
            cols = np.arange(int(m) - 14, int(m) + 15)
            w = np.clip(img[r, cols], 0, None)
            m = w @ cols / w.sum()
            out.append(w @ (cols - m) ** 2 / w.sum())
        return float(np.median(out))

    v0, v1 = variance(sharp.render_float_at(0.05, motion)), variance(
        blur.render_float_at(0.05, motion))
    box = (speed * exposure) ** 2 * (1 - 1 / n**2) / 12     # n even samples over the exposure
    assert speed * exposure > 3.0                           # a blur of several pixels
    assert np.sqrt(v1 - v0) == pytest.approx(np.sqrt(box), rel=0.05)


def test_lens_distortion_moves_grid_corners_by_the_brown_conrady_amount():
    cam = _camera()
    k = site.lens_distortion_presets()["action"]["k"]
    sq = 24                                            # checker squares of 24 px (4x: 96)
    ys, xs = np.mgrid[0:4 * cam.height, 0:4 * cam.width]
    board = np.where(((xs // (4 * sq)) + (ys // (4 * sq))) % 2 == 0, 200.0, 50.0)
    board = cv2.GaussianBlur(board.astype(np.float32), (0, 0), 4 * 0.6)
    r = SiteRenderer(TRUSS, cam, seed=1, max_motion=0.005, background=board,
                     background_scale=4, effects=SiteEffects(distortion=tuple(k)))
    img = r.render_float_at(0.0, _still())
    covered = np.zeros(img.size, bool)
    covered[r.frags.pixels] = True
    covered = covered.reshape(img.shape)
    gu, gv = np.meshgrid(np.arange(1, cam.width // sq) * sq - 0.5,
                         np.arange(1, cam.height // sq) * sq - 0.5)
    corners = np.c_[gu.ravel(), gv.ravel()]            # undistorted corner positions
    want = distort_pixels(corners, cam.K, k)
    keep = []
    for i, (u, v) in enumerate(want):
        if 10 < u < cam.width - 10 and 10 < v < cam.height - 10 and \
                np.linalg.norm(want[i] - corners[i]) < 4.0 and \
                not covered[int(v) - 8:int(v) + 9, int(u) - 8:int(u) + 9].any():
            keep.append(i)
    assert len(keep) > 15
    start = corners[keep].astype(np.float32).reshape(-1, 1, 2)   # start where no lens puts them
    img8 = np.clip(img, 0, 255).astype(np.float32)
    got = cv2.cornerSubPix(img8, start.copy(), (7, 7), (-1, -1),
                           (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4))
    shift = np.linalg.norm(want[keep] - corners[keep], axis=1)
    err = np.linalg.norm(got.reshape(-1, 2) - want[keep], axis=1)
    assert np.median(shift) > 1.0                      # the lens moves them by pixels
    assert np.median(err) < 0.05 and err.max() < 0.15, (np.median(err), err.max())

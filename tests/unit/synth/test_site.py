"""Site effects for the renderer (trussnb.synth.site): each against the number it is set to."""
import cv2
import numpy as np
import pytest
from scipy.signal import welch

from trussnb.synth import site
from trussnb.synth.site import (SensorNoise, distort_normalised, ego_rotation, frame_times,
                                illumination_gain, lens_distortion_presets,
                                painted_steel_texture, site_background, undistort_normalised)

# ----- ego_rotation -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def jitter_record():
    t = np.arange(0.0, 600.0, 1 / 200)
    th = ego_rotation(t, seed=5, jitter_rms_rad=4e-5, drift_rad_per_s=0.0,
                      walk_rad_per_sqrt_s=0.0, axes_weights=(1.0, 0.5, 0.25))
    return t, th


def test_ego_jitter_rms_matches_the_parameter_per_axis(jitter_record):
    _, th = jitter_record
    rms = np.sqrt(np.mean(th ** 2, axis=0))
    print("ego jitter RMS [rad]:", rms, "expected", 4e-5 * np.array([1, 0.5, 0.25]))
    np.testing.assert_allclose(rms, 4e-5 * np.array([1.0, 0.5, 0.25]), rtol=0.10)
    # the three axes are independent draws
    assert abs(np.corrcoef(th[:, 0], th[:, 1])[0, 1]) < 0.1


def test_ego_jitter_energy_is_in_the_band_with_a_1_over_f_slope(jitter_record):
    _, th = jitter_record
    f, P = welch(th[:, 0], fs=200.0, nperseg=8192)
    band = (f >= 0.5) & (f <= 20.0)
    frac = P[band].sum() / P.sum()
    # 1/f: equal power per octave, so PSD·f is flat inside the band
    oct1 = (P * f)[(f >= 1) & (f < 2)].mean()
    oct2 = (P * f)[(f >= 8) & (f < 16)].mean()
    print(f"ego jitter: {frac:.3f} of the variance in 0.5-20 Hz; f·PSD 1-2 Hz / 8-16 Hz "
          f"= {oct1 / oct2:.2f}")
    assert frac > 0.9
    assert P[(f > 40)].sum() / P.sum() < 1e-3
    assert 0.7 < oct1 / oct2 < 1.4


def test_ego_rotation_is_seeded_and_pointwise():
    t = np.sort(np.random.default_rng(0).uniform(0, 30, 4000))
    a = ego_rotation(t, seed=7)
    np.testing.assert_array_equal(a, ego_rotation(t, seed=7))
    assert np.abs(a - ego_rotation(t, seed=8)).max() > 1e-6
    # a value does not depend on the other times asked (nor on the record's length)
    sub = t[1234:1240]
    b = ego_rotation(sub, seed=7)
    np.testing.assert_allclose(b, a[1234:1240], rtol=0, atol=1e-14)
    c = ego_rotation(np.r_[sub, 95.0], seed=7)[:-1]
    np.testing.assert_allclose(c, a[1234:1240], rtol=0, atol=1e-14)
    # and it is continuous: a rolling-shutter row 30 µs later moves by ~nothing
    d = ego_rotation(sub + 30e-6, seed=7) - b
    assert np.abs(d).max() < 1e-6


def test_ego_drift_and_walk_add_the_configured_low_frequency_motion():
    t = np.linspace(0, 60, 601)
    th = ego_rotation(t, seed=2, jitter_rms_rad=0.0, walk_rad_per_sqrt_s=0.0,
                      drift_rad_per_s=1e-5)
    rate = np.linalg.norm(th[-1] - th[0]) / 60
    np.testing.assert_allclose(rate, 1e-5, rtol=1e-9)
    walks = np.array([ego_rotation([10.0], seed=s, jitter_rms_rad=0.0, drift_rad_per_s=0.0,
                                   walk_rad_per_sqrt_s=2e-6, axes_weights=(1, 0, 0))[0, 0]
                      for s in range(400)])
    assert 0.85 < walks.std() / (2e-6 * np.sqrt(10.0)) < 1.15
    assert ego_rotation([0.0], seed=3)[0, 0] == pytest.approx(
        ego_rotation([0.0], seed=3, walk_rad_per_sqrt_s=0.0)[0, 0], abs=1e-12)  # W(0) = 0


# ----- illumination_gain ------------------------------------------------------------------


def test_cloud_dips_have_the_configured_depth():
    t = np.arange(0, 3000, 0.01)
    g = illumination_gain(t, seed=4, cloud_depth=0.2, cloud_period_s=150.0,
                          cloud_duration_s=(5.0, 10.0), depth_spread=0.0, ae_step=0.0)
    below = g < 1 - 0.1
    edges = np.flatnonzero(np.diff(below.astype(int)))
    minima = np.array([g[a:b + 1].min() for a, b in zip(edges[::2], edges[1::2])])
    print(f"clouds: {len(minima)} dips, median minimum {np.median(minima):.4f}")
    assert len(minima) >= 10
    np.testing.assert_allclose(np.median(minima), 0.8, atol=1e-3)
    assert minima.max() < 0.8 + 1e-3            # no dip shallower than configured
    assert g.max() <= 1.0
    assert np.abs(np.diff(g)).max() < 0.01      # smooth: no jumps without an AE


def test_ae_steps_have_the_configured_size_and_compensate_the_cloud():
    t = np.arange(0, 1200, 0.01)
    cloud = illumination_gain(t, seed=9, ae_step=0.0)
    g = illumination_gain(t, seed=9, ae_step=0.04, ae_deadband=0.05)
    ratio = g / cloud                                    # the AE's exposure alone
    jumps = np.diff(np.log(ratio))
    steps = jumps[np.abs(jumps) > 1e-9]
    print(f"AE: {len(steps)} steps in 20 min ({len(steps) / 20:.1f}/min); cloud min "
          f"{cloud.min():.3f}, gain min {g.min():.3f}")
    assert len(steps) >= 4
    np.testing.assert_allclose(np.abs(steps), np.log1p(0.04), rtol=1e-9)
    assert np.all(np.isin(np.round(np.log(ratio) / np.log1p(0.04), 6), np.arange(-20, 21)))
    # the AE pulls the brightness back towards 1 during a dip
    assert np.abs(np.log(g)).max() < np.abs(np.log(cloud)).max()
    with pytest.raises(ValueError, match="hunts"):
        illumination_gain(t, seed=9, ae_step=0.04, ae_deadband=0.01)


def test_illumination_gain_is_pointwise():
    t = np.arange(0, 300, 0.05)
    g = illumination_gain(t, seed=3)
    np.testing.assert_array_equal(illumination_gain(t[2000:2010], seed=3), g[2000:2010])


# ----- SensorNoise ------------------------------------------------------------------------


def _flat(level, shape=(384, 512)):
    return np.full(shape, level, np.float32)


def test_photon_transfer_slope_is_the_conversion_gain():
    sn = SensorNoise(512, 384, seed=1)
    rng = np.random.default_rng(0)
    levels = np.array([20.0, 50, 80, 110, 140, 170, 200, 230])
    means, var = [], []
    for L in levels:
        y1 = sn.apply(_flat(L), rng).astype(float)
        y2 = sn.apply(_flat(L), rng).astype(float)
        means.append(0.5 * (y1.mean() + y2.mean()))
        var.append(np.var(y1 - y2) / 2)                 # EMVA 1288: the FPN cancels
    slope, icpt = np.polyfit(means, var, 1)
    print(f"PTC: slope {slope:.5f} DN/e- (K = {sn.K:.5f}), intercept {icpt:.3f} DN^2 "
          f"(read² K² + 1/12 = {(3 * sn.K) ** 2 + 1 / 12:.3f}); σ at 128 DN "
          f"{np.sqrt(np.interp(128, means, var)):.2f} DN")
    assert slope == pytest.approx(sn.K, rel=0.10)
    assert icpt == pytest.approx((3 * sn.K) ** 2 + 1 / 12, abs=0.1)
    assert 1.5 < np.sqrt(np.interp(128, means, var)) < 2.5


def test_photon_transfer_follows_a_different_gain():
    sn = SensorNoise(512, 384, seed=1, full_well_e=2000.0, read_noise_e=5.0)
    rng = np.random.default_rng(1)
    m, v = [], []
    for L in (30.0, 90.0, 150.0):
        y1, y2 = (sn.apply(_flat(L), rng).astype(float) for _ in range(2))
        m.append(y1.mean())
        v.append(np.var(y1 - y2) / 2)
    assert np.polyfit(m, v, 1)[0] == pytest.approx(255 / 2000, rel=0.10)


def test_prnu_from_the_mean_of_many_flat_frames_and_the_pattern_is_fixed():
    sn = SensorNoise(512, 384, seed=2, prnu=0.012)
    rng = np.random.default_rng(3)
    n = 24
    bright = [sn.apply(_flat(200.0), rng).astype(float) for _ in range(n)]
    dim = [sn.apply(_flat(20.0), rng).astype(float) for _ in range(n)]
    diff = np.mean(bright, 0) - np.mean(dim, 0)
    # EMVA 1288: spatial variance of the averaged image less the temporal part left in it
    temporal = (np.var(bright, axis=0, ddof=1).mean() + np.var(dim, axis=0, ddof=1).mean()) / n
    prnu = np.sqrt(diff.var() - temporal) / diff.mean()
    print(f"PRNU measured {prnu:.4f} (set 0.012)")
    assert prnu == pytest.approx(0.012, rel=0.10)
    # the same seed is the same camera; another seed another pattern
    np.testing.assert_array_equal(SensorNoise(512, 384, seed=2, prnu=0.012).A, sn.A)
    assert not np.array_equal(SensorNoise(512, 384, seed=3, prnu=0.012).A, sn.A)


def test_sensor_output_is_clipped_uint8_and_column_fpn_shows_in_the_mean():
    sn = SensorNoise(256, 128, seed=4, column_fpn_e=200.0, prnu=0.0, dsnu_e=0.0)
    rng = np.random.default_rng(0)
    img = np.tile(np.linspace(-20, 300, 256, dtype=np.float32), (128, 1))
    y = sn.apply(img, rng)
    assert y.dtype == np.uint8 and y[:, 0].max() == 0 and y[:, -1].min() == 255
    mean = np.mean([sn.apply(_flat(100.0, (128, 256)), rng) for _ in range(8)], axis=0)
    col = mean.mean(0)
    assert col.std() == pytest.approx(sn.K * 200.0, rel=0.2)
    with pytest.raises(ValueError, match="shape"):
        sn.apply(_flat(100.0), rng)


# ----- frame_times ------------------------------------------------------------------------


def test_frame_times_jitter_drops_and_order():
    fps, n = 120.0, 200_000
    ft = frame_times(n, fps, seed=3, jitter_std_s=6e-4, drop_rate=0.002)
    times, dropped = ft                                   # a named 2-tuple
    assert times.shape == (n,) and np.all(np.diff(times) > 0) and dropped is ft.dropped
    resid = ft.times - ft.index / fps
    n_nominal = ft.index[-1] + 1
    expect = 0.002 * n_nominal
    print(f"frame_times: jitter std {resid.std() * 1e3:.4f} ms (0.6), {len(ft.dropped)} drops "
          f"(expected {expect:.0f} ± {np.sqrt(expect):.0f})")
    assert resid.std() == pytest.approx(6e-4, rel=0.03)
    assert abs(len(ft.dropped) - expect) < 4 * np.sqrt(expect)
    # every nominal index below the last is either stored or dropped, exactly once
    assert np.array_equal(np.sort(np.r_[ft.index, ft.dropped]), np.arange(n_nominal))
    # after a drop the later frames are one period later
    k = int(np.searchsorted(ft.index, ft.dropped[0]))
    assert ft.times[k] - ft.times[k - 1] == pytest.approx(2 / fps, abs=5e-3)
    # a longer video starts with the same frames
    short = frame_times(5000, fps, seed=3, jitter_std_s=6e-4, drop_rate=0.002)
    np.testing.assert_array_equal(short.times, ft.times[:5000])


def test_frame_times_without_drops_or_jitter_are_nominal():
    ft = frame_times(1000, 30.0, seed=1, jitter_std_s=0.0, drop_rate=0.0)
    np.testing.assert_allclose(ft.times, np.arange(1000) / 30.0)
    assert ft.dropped.size == 0


# ----- painted-steel texture --------------------------------------------------------------

TEXEL, LENGTH, RADIUS = 1.5e-3, 0.40, 0.00777


def _tex_shape(length=LENGTH, radius=RADIUS):
    """The renderer's sizing (Renderer._build_textures)."""
    n_ang = int(np.ceil(2 * np.pi * radius / TEXEL))
    pad = int(np.ceil(radius / TEXEL)) + 3
    return (int(np.ceil(length / TEXEL)) + 2 * pad + 1, n_ang), pad


def _grad_energy(tex):
    gs = np.diff(tex, axis=0)
    ga = np.diff(np.concatenate([tex, tex[:, :1]], 1), axis=1)[:-1]
    return gs ** 2 + ga ** 2


def test_painted_steel_is_uniform_mid_member_and_textured_at_the_ends():
    shape, pad = _tex_shape()
    tex = painted_steel_texture(shape, np.random.default_rng(0), texel_m=TEXEL,
                                length_m=LENGTH, radius_m=RADIUS)
    assert tex.dtype == np.float32 and tex.shape == shape
    s = (np.arange(shape[0]) - pad) * TEXEL
    mid = (s > 0.1 * LENGTH) & (s < 0.9 * LENGTH)
    ends = (np.minimum(s, LENGTH - s) < 0.032) & (np.minimum(s, LENGTH - s) > -0.002)
    e = _grad_energy(tex)
    ratio = e[ends[:-1]].mean() / e[mid[:-1]].mean()
    print(f"paint: mid-member albedo {tex[mid].mean():.3f} ± {tex[mid].std():.4f}; gradient "
          f"energy ends / mid = {ratio:.0f}")
    assert 0.45 < tex[mid].mean() < 0.6
    assert tex[mid].std() < 0.03
    assert ratio >= 10
    # the speckle atlas it replaces is anything but uniform
    from trussnb.synth.render import speckle_texture
    assert speckle_texture(shape, np.random.default_rng(0))[mid].std() > 5 * tex[mid].std()


def test_painted_steel_has_no_features_finer_than_two_texels():
    shape, _ = _tex_shape()
    tex = painted_steel_texture(shape, np.random.default_rng(1), texel_m=TEXEL, length_m=LENGTH,
                                radius_m=RADIUS, markers=True)
    spec = np.abs(np.fft.fft(tex - tex.mean(), axis=0)) ** 2
    f = np.abs(np.fft.fftfreq(shape[0]))                      # cycles per texel
    # features ≥ 2 texels: next to no power above 1/4 cycle per texel
    assert spec[f > 0.25].sum() / spec.sum() < 0.01


def test_markers_give_high_contrast_targets_seen_from_every_side():
    shape, pad = _tex_shape()
    kw = dict(texel_m=TEXEL, length_m=LENGTH, radius_m=RADIUS)
    plain = painted_steel_texture(shape, np.random.default_rng(2), **kw)
    marked = painted_steel_texture(shape, np.random.default_rng(2), markers=True, **kw)
    for sc in (0.055, LENGTH - 0.055):                     # the default: next to both joints
        row = pad + int(round(sc / TEXEL))
        win = marked[row - 5:row + 6]
        # from every viewing direction (the ±45° facing it) the band shows black and white
        n_ang, q = shape[1], shape[1] // 8
        contrast = np.array([np.ptp(win[:, np.arange(c - q, c + q + 1) % n_ang])
                             for c in range(n_ang)])
        print(f"marker band at s = {sc:.3f} m: contrast {contrast.min():.2f}..{contrast.max():.2f}"
              f" (plain {np.ptp(plain[row - 5:row + 6]):.2f})")
        assert contrast.min() > 0.7
        assert np.ptp(plain[row - 5:row + 6]) < 0.1
    far = np.ones(shape[0], bool)
    for sc in (0.055, LENGTH - 0.055):
        far &= np.abs(np.arange(shape[0]) - pad - sc / TEXEL) > 0.017 / TEXEL  # 6σ past the edge
    np.testing.assert_allclose(marked[far], plain[far], atol=1e-4)
    # a sticker facing one direction: contrast there, paint on the far side
    st = painted_steel_texture(shape, np.random.default_rng(2), markers=True,
                               marker_positions_m=(0.2,), marker_angle_rad=1.0, **kw)
    row = pad + int(round(0.2 / TEXEL))
    col = int(round(1.0 / (2 * np.pi) * shape[1]))
    opp = (col + shape[1] // 2) % shape[1]
    assert np.ptp(st[row - 5:row + 6, col - 3:col + 4]) > 0.7
    assert np.ptp(st[row - 5:row + 6, opp]) < 0.1


# ----- site background --------------------------------------------------------------------


@pytest.mark.parametrize("size", [(1920, 1080), (640, 360)])
def test_site_static_points_are_strong_corners(size):
    W, H = size
    img, pts = site_background(W, H, np.random.default_rng(0))
    assert img.shape == (H, W) and img.dtype == np.float32 and len(pts) == 10
    eig = cv2.cornerMinEigenVal(img, blockSize=5, ksize=3)
    at = np.array([eig[int(round(v)), int(round(u))] for u, v in pts])
    # and its peak, a pixel or two inside the corner
    local = np.array([eig[int(v) - 3:int(v) + 4, int(u) - 3:int(u) + 4].max() for u, v in pts])
    ratio = at / np.median(eig)
    print(f"site {W}x{H}: corner response at the points / image median: min "
          f"{ratio.min():.0f}, median {np.median(ratio):.0f}")
    assert ratio.min() > 20
    assert local.min() / np.median(eig) > 50
    # the soft scenery alone has no such corners there
    base = site._soft_background(W, H, np.random.default_rng(0))
    e0 = cv2.cornerMinEigenVal(base, blockSize=5, ksize=3)
    assert np.median([e0[int(round(v)), int(round(u))] for u, v in pts]) < 0.1 * np.median(at)


def test_site_background_uses_a_given_base_and_options():
    base = np.full((360, 640), 120.0, np.float32)
    img, pts = site_background(640, 360, np.random.default_rng(1), base=base, abutments=("left",),
                               sign=False, ground=False)
    assert len(pts) == 3
    assert np.all(img[:150, 200:] == pytest.approx(120.0, abs=1e-3))  # nothing drawn up there
    with pytest.raises(ValueError, match="abutments"):
        site_background(640, 360, np.random.default_rng(1), abutments=("middle",))


# ----- lens distortion --------------------------------------------------------------------


def _grid(rmax, n=41):
    x, y = np.meshgrid(np.linspace(-rmax, rmax, n), np.linspace(-0.6 * rmax, 0.6 * rmax, n))
    return x.ravel(), y.ravel()


@pytest.mark.parametrize("name", ["action", "standard"])
def test_distortion_round_trip_and_agreement_with_opencv(name):
    k = lens_distortion_presets()[name]["k"]
    k_t = k + np.array([0, 0, 8e-4, -5e-4, 0])                  # with some tangential terms
    x, y = _grid(1.0)
    # distort = OpenCV's projectPoints with K = I
    X = np.stack([x, y, np.ones_like(x)], -1)
    proj, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), np.eye(3), k_t)
    xd, yd = distort_normalised(x, y, k_t)
    np.testing.assert_allclose(np.c_[xd, yd], proj.reshape(-1, 2), atol=1e-12)
    xu, yu = undistort_normalised(xd, yd, k_t)
    err = np.hypot(xu - x, yu - y).max()
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 2000, 1e-16)
    cvu = cv2.undistortPoints(np.c_[xd, yd].reshape(-1, 1, 2), np.eye(3), k_t,
                              criteria=crit).reshape(-1, 2)
    cv5 = cv2.undistortPoints(np.c_[xd, yd].reshape(-1, 1, 2), np.eye(3), k_t).reshape(-1, 2)
    print(f"{name}: round trip {err:.1e}; vs OpenCV iterated "
          f"{np.abs(cvu - np.c_[xu, yu]).max():.1e}, vs its default 5 iterations "
          f"{np.abs(cv5 - np.c_[xu, yu]).max():.1e}")
    assert err < 1e-10
    np.testing.assert_allclose(np.c_[xu, yu], cvu, atol=1e-9)


def test_action_camera_is_a_strong_barrel_and_standard_is_mild():
    p = lens_distortion_presets()
    xd, _ = distort_normalised(1.0, 0.0, p["action"]["k"])
    assert xd < 0.85                                        # > 15 % at r = 1: barrel
    xs, _ = distort_normalised(1.0, 0.0, p["standard"]["k"])
    assert 0.95 < xs < 1.0
    assert all("source" in v and len(v["k"]) == 5 for v in p.values())

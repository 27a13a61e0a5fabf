"""The subset tracker (issue 16, item 6): IC-GN on ZNSSD against known warps of a real texture;
the integer-pixel search before IC-GN, clipped edge subsets, one-line errors, full bit depth."""
import warnings

import numpy as np
import pytest
from scipy import ndimage
from skimage import data

from trussnb.method.dic import DICError, ReferenceSubset, match_subset, match_subsets

# a real photograph, 512 x 512, band-limited as a camera's optics would (σ = 1 px)
IMG = ndimage.gaussian_filter(data.camera().astype(float), 1.0)
C = np.array([250.0, 260.0])               # subset centre (u, v)


def _affine(img, p, c):
    """``img`` deformed by the warp p about c: a reference point x goes to W(x)."""
    u, ux, uy, v, vx, vy = p
    A = np.array([[1 + vy, vx], [uy, 1 + ux]])          # (row, col) order
    t = np.array([v, u])
    cc = c[::-1]
    Ai = np.linalg.inv(A)
    # output pixel y comes from input x = c + A^-1 (y - c - t)
    return ndimage.affine_transform(img, Ai, offset=cc - Ai @ (cc + t), order=5,
                                    mode="reflect")


def test_icgn_recovers_a_known_affine_warp_to_a_hundredth_of_a_pixel():
    p_true = np.array([0.37, 0.004, -0.002, -0.21, 0.003, 0.005])
    g = _affine(IMG, p_true, C)
    ref = ReferenceSubset(IMG, C, 41)
    m = match_subset(ref, ndimage.spline_filter(g, order=3))
    assert m.converged and m.zncc > 0.999
    assert abs(m.p[0] - p_true[0]) < 0.01 and abs(m.p[3] - p_true[3]) < 0.01, m.p
    np.testing.assert_allclose(m.p[[1, 2, 4, 5]], p_true[[1, 2, 4, 5]], atol=5e-4)


def test_a_sinusoidal_subpixel_motion_is_measured_with_unit_gain():
    """No interpolation gain bias: the least-squares gain of the measured against
    the imposed motion is 1.00 ± 0.01 (KLT's was 0.85–1.10 per sensor)."""
    t = np.arange(30) / 120.0
    du = 0.3 * np.sin(2 * np.pi * 6 * t)
    dv = 0.2 * np.sin(2 * np.pi * 9 * t + 0.5)
    ref = ReferenceSubset(IMG, C, 31)
    got, p = [], None
    F = np.fft.fft2(IMG)
    for a, b in zip(du, dv):
        frame = np.real(np.fft.ifft2(ndimage.fourier_shift(F, (b, a))))
        frame = np.round(frame)                     # 8-bit quantisation, as a camera
        m = match_subset(ref, ndimage.spline_filter(frame, order=3), p)
        p = m.p
        got.append((m.p[0], m.p[3]))
    got = np.array(got)
    for k, true in enumerate((du, dv)):
        gain = float(got[:, k] @ true / (true @ true))
        assert abs(gain - 1) < 0.01, (k, gain)
        assert np.sqrt(np.mean((got[:, k] - true) ** 2)) < 0.01


def test_a_flat_or_outside_subset_is_a_clear_error():
    flat = np.full((100, 100), 128.0)
    with pytest.raises(DICError, match="no texture"):
        ReferenceSubset(flat, (50, 50), 21)
    stripes = np.tile(100 + 50 * np.sin(np.arange(100) / 2.0), (100, 1))
    with pytest.raises(DICError, match="texture in one direction only"):
        ReferenceSubset(stripes, (50, 50), 21)
    with pytest.raises(DICError, match="leaves the"):
        ReferenceSubset(IMG, (2, 250), 21)            # 10 columns inside: below 11
    with pytest.raises(DICError, match=r"lies outside the 512×512 frame"):
        ReferenceSubset(IMG, (-3, 250), 41)
    ref = ReferenceSubset(IMG, (30, 250), 41)
    with pytest.raises(DICError, match="leaves the frame"):
        match_subset(ref, ndimage.spline_filter(IMG, order=3), np.array([-20.0, 0, 0, 0, 0, 0]))


def test_track_subsets_follows_a_known_motion_through_a_video(tmp_path):
    from trussnb.io.video import VideoWriter
    from trussnb.stages.video_tracking import track_subsets

    t = np.arange(24) / 120.0
    du, dv = 0.4 * np.sin(2 * np.pi * 5 * t), -0.25 * np.sin(2 * np.pi * 8 * t)
    F = np.fft.fft2(IMG)                     # shift the whole photograph, then crop: no wrap
    with VideoWriter(tmp_path / "v.avi", 120.0, (200, 160), codec="ffv1") as vw:
        for a, b in zip(du, dv):
            fr = np.real(np.fft.ifft2(ndimage.fourier_shift(F, (b, a))))[180:340, 160:360]
            vw.write(np.clip(np.round(fr), 0, 255).astype(np.uint8))
    ds = track_subsets(tmp_path / "v.avi", np.array([[100.3, 80.6], [60.0, 50.0]]), ["A", "B"],
                       subset=31, progress=False)
    assert bool(ds.converged.all()) and float(ds.zncc.min()) > 0.99
    # 8-bit frames: the quantisation-noise limit of a 31 px subset of this texture is
    # a few thousandths of a px per axis; allow a few times that
    for k in range(2):
        d = ds.displacement_px.values[:, k]
        assert np.sqrt(np.mean((d - np.c_[du, dv] + [du[0], dv[0]]) ** 2)) < 0.02


def test_stage_03_and_the_track_command_use_dic_when_asked(tmp_path, capsys):
    from tests.helpers.case_folder import minimal_case
    from trussnb.io.params import load_params
    from trussnb.io.video import VideoWriter
    from trussnb.run.cli import main
    from trussnb.stages.track import track_case

    t = np.arange(16) / 120.0
    du, dv = 0.3 * np.sin(2 * np.pi * 6 * t), 0.2 * np.sin(2 * np.pi * 9 * t)
    F = np.fft.fft2(IMG)
    folder = tmp_path / "undamaged"
    with VideoWriter(folder / "video.avi", 120.0, (200, 160), codec="ffv1") as vw:
        for a, b in zip(du, dv):
            fr = np.real(np.fft.ifft2(ndimage.fourier_shift(F, (b, a))))[180:340, 160:360]
            vw.write(np.clip(np.round(fr), 0, 255).astype(np.uint8))
    minimal_case(folder, {"S1": (90.0, 80.0)}, 1920)
    p = load_params("undamaged", "quick").replace(**{"tracking.detector": "DIC",
                                                     "tracking.roi_size_px": 31.0})
    ds = track_case(p, folder, progress=False)
    assert "zncc" in ds and "track" not in ds                 # subsets, not features
    d = ds.displacement_px.sel(point="S1").values
    assert np.sqrt(np.mean((d - np.c_[du, dv] + [du[0], dv[0]]) ** 2)) < 0.02
    pts = tmp_path / "p.csv"
    pts.write_text("label,u,v\nA,90,80\n")
    assert main(["track", str(folder / "video.avi"), str(pts), "--out", str(tmp_path / "o.nc"),
                 "--detector", "DIC", "--roi", "31", "--quiet"]) == 0
    assert "subset matching, 16 of 16 matches converged" in capsys.readouterr().out


def test_local_coefficients_match_as_the_whole_frames_do():
    """The B-spline prefilter of a window around the subset instead of the whole frame
    (what makes the tracker fast) moves the match by < 1e-4 px."""
    from trussnb.method.dic import local_coefficients

    p_true = np.array([1.37, 0.002, -0.001, -0.61, 0.001, 0.003])
    g = np.round(_affine(IMG, p_true, C))
    ref = ReferenceSubset(IMG, C, 41)
    whole = match_subset(ref, ndimage.spline_filter(g, order=3))
    p0 = np.array([1.0, 0, 0, -0.5, 0, 0])              # the previous frame's warp
    coeffs, origin = local_coefficients(g, ref, p0)
    assert coeffs.shape[0] < 100 and coeffs.shape[1] < 100
    local = match_subset(ref, coeffs, p0, origin=origin)
    assert local.converged and whole.converged
    np.testing.assert_allclose(local.p[[0, 3]], whole.p[[0, 3]], atol=1e-4)


def test_a_flat_subset_is_named_and_a_lost_one_is_warned(tmp_path):
    from trussnb.io.video import VideoWriter
    from trussnb.stages.video_tracking import track_subsets

    img = np.clip(IMG[100:260, 100:340], 0, 255)
    img[:, :60] = 128.0                                  # a flat, textureless strip
    with VideoWriter(tmp_path / "v.avi", 120.0, (240, 160), codec="ffv1") as vw:
        for k in range(4):
            vw.write(np.rint(ndimage.shift(img, (0, 0.3 * k), order=3,
                                           mode="nearest")).astype(np.uint8))
    with pytest.raises(DICError, match="point flat: .*no texture"):
        track_subsets(tmp_path / "v.avi", np.array([[30.0, 80.0], [150.0, 80.0]]),
                      ["flat", "ok"], subset=21, progress=False)
    with pytest.warns(UserWarning, match="lost edge in 3 frames"):
        ds = track_subsets(tmp_path / "v.avi", np.array([[150.0, 80.0], [228.5, 80.0]]),
                           ["ok", "edge"], subset=21, progress=False)
    assert np.isfinite(ds.displacement_px.sel(point="ok").values).all()
    assert abs(float(ds.displacement_px.sel(point="ok").values[-1, 0]) - 0.9) < 0.05


def _speckle(sigma, seed=0, n=256):
    """A fine random speckle (correlation length ~ sigma px), grey 128 ± 40."""
    sp = ndimage.gaussian_filter(np.random.default_rng(seed).normal(0, 1, (n, n)), sigma)
    return 128 + 40 * sp / sp.std()


def test_a_motion_of_2_4_px_per_frame_is_found_by_the_integer_search():
    """Steps of 2.4 px per axis and frame on a fine speckle: IC-GN from the previous
    frame's warp alone (``search=0``, the tracker before the search) falls into false
    minima; with the search every point is tracked within 0.02 px in every frame."""
    F = np.fft.fft2(_speckle(0.8))
    k = np.arange(8)
    du, dv = 2.4 * k, -2.4 * k
    frames = [np.clip(np.rint(np.real(np.fft.ifft2(ndimage.fourier_shift(F, (b, a))))), 0,
                      255).astype(np.uint8)[40:200, 28:228] for a, b in zip(du, dv)]
    pts = np.array([[70.3, 90.6], [60.0, 110.0], [80.0, 100.0]])
    truth = np.c_[du, dv][:, None, :]
    old = match_subsets(frames, pts, "ABC", subset=21, search=0)
    assert (np.nanmax(np.abs(old.displacement - truth), axis=(0, 2)) > 1).sum() >= 2
    new = match_subsets(frames, pts, "ABC", subset=21)
    assert new.converged.all() and new.zncc.min() > 0.99
    assert np.abs(new.displacement - truth).max() < 0.02
    # any dtype: float32 frames of the same values give the same result bit for bit
    f32 = match_subsets([f.astype(np.float32) for f in frames], pts, "ABC", subset=21)
    np.testing.assert_array_equal(f32.displacement, new.displacement)


@pytest.mark.parametrize("noise", [0.0, 3.0])
def test_the_search_leaves_a_subpixel_track_unchanged_bit_for_bit(noise):
    """Where the motion between frames is well below a pixel IC-GN starts from the
    previous warp as before the search: the same numbers as ``search=0``. With
    camera noise (σ 3 grey levels) IC-GN's matches score below ``zncc_min`` or do not
    converge in 40 iterations, so the search runs, and confirms them."""
    t = np.arange(12) / 120.0
    F = np.fft.fft2(IMG)
    rng = np.random.default_rng(5)
    frames = [np.rint(np.real(np.fft.ifft2(ndimage.fourier_shift(F, (b, a)))))[180:340, 160:360]
              + rng.normal(0, noise, (160, 200))
              for a, b in zip(0.4 * np.sin(2 * np.pi * 5 * t), -0.3 * np.sin(2 * np.pi * 8 * t))]
    pts = np.array([[100.3, 80.6], [60.0, 50.0]])
    a = match_subsets(frames, pts, "AB", subset=31)
    b = match_subsets(frames, pts, "AB", subset=31, search=0)
    for name in ("displacement", "zncc", "iterations", "converged"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    if noise:
        assert not (b.converged & (b.zncc >= 0.9)).all()       # the search did run


def test_a_periodic_texture_does_not_pull_a_subset_to_its_twin():
    """A grating repeats every (3, 3.5) px: the integer search finds twins of the
    subset as good as the subset, sampled at integers often better; IC-GN still
    starts from the previous warp, and the track is unchanged bit for bit."""
    y, x = np.mgrid[:256, :256]
    noise = ndimage.gaussian_filter(np.random.default_rng(0).normal(0, 8, (256, 256)), 1)
    F = np.fft.fft2(128 + 40 * np.sin(2 * np.pi * x / 6) * np.sin(2 * np.pi * y / 7) + noise)
    t = np.arange(16) / 120.0
    du, dv = 0.5 * np.sin(2 * np.pi * 5 * t), -0.4 * np.sin(2 * np.pi * 7 * t)
    frames = [np.rint(np.real(np.fft.ifft2(ndimage.fourier_shift(F, (b, a)))))[40:200, 28:228]
              for a, b in zip(du, dv)]
    pts = np.array([[70.3, 90.6], [80.0, 100.0]])
    a = match_subsets(frames, pts, "AB", subset=21)
    b = match_subsets(frames, pts, "AB", subset=21, search=0)
    np.testing.assert_array_equal(a.displacement, b.displacement)
    assert np.abs(a.displacement - np.c_[du, dv][:, None, :]).max() < 0.01


def _moving_strip(rows, du, dv, top=200):
    """Frames ``rows`` high (200 wide) cut from the photograph shifted by (du, dv)."""
    F = np.fft.fft2(IMG)
    return [np.rint(np.real(np.fft.ifft2(ndimage.fourier_shift(F, (b, a)))))[top:top + rows,
                                                                              160:360]
            for a, b in zip(du, dv)]


def test_a_subset_at_the_frames_edge_is_clipped_with_a_warning_and_tracked():
    t = np.arange(12) / 120.0
    du, dv = 0.4 * np.sin(2 * np.pi * 5 * t), 0.3 * np.sin(2 * np.pi * 8 * t)
    frames = _moving_strip(40, du, dv)
    # the 31 px subset at row 26 of 40 rows keeps rows 11-36 (3 px from the edge): 26
    with pytest.warns(UserWarning, match=r"point A: the 31×31 px subset at \(100\.0, 26\.0\) "
                                         r"reaches the edge of the 200×40 frame; clipped to "
                                         r"31×26 px"):
        m = match_subsets(frames, np.array([[100.0, 26.0]]), ["A"], subset=31)
    assert m.converged.all() and m.zncc.min() > 0.99
    err = m.displacement[:, 0] - np.c_[du, dv]
    assert np.sqrt(np.mean(err ** 2, axis=0)).max() < 0.02, err


def test_a_subset_clipped_below_the_minimum_is_a_one_line_error():
    frames = _moving_strip(12, [0.0, 0.1], [0.0, 0.1])
    with pytest.raises(DICError) as e:
        match_subsets(frames, np.array([[50.0, 50.0], [100.0, 6.0]]), ["ok", "B7"], subset=31)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith("point ok: ")                  # the first point is refused first
    with pytest.raises(DICError) as e:
        match_subsets(frames, np.array([[100.0, 6.0]]), ["B7"], subset=31)
    assert str(e.value) == ("point B7: the 31×31 px subset at (100.0, 6.0) leaves the 200×12 "
                            "frame and its part inside (31×6 px, 3 px from the edge) is below "
                            "the 11×11 px minimum: pick a point further from the edge or a "
                            "smaller subset")
    with pytest.raises(DICError, match="point B7: the point at \\(250.0, 6.0\\) lies outside "
                                       "the 200×12 frame"):
        match_subsets(frames, np.array([[250.0, 6.0]]), ["B7"], subset=31)


def test_full_bit_depth_tracks_a_low_contrast_texture_better_than_8_bit(tmp_path):
    """A 12-bit recording (Photron .cih + .mraw) of a texture spanning 0-16 grey levels
    of 8 bits: track_subsets reads it at full depth and measures the motion within
    0.02 px; rounded to 8 bits, the same frames give several times the error."""
    import pyMRAW

    from trussnb.io.video import VideoReader
    from trussnb.stages.video_tracking import track_subsets

    t = np.arange(16) / 120.0
    du, dv = 0.4 * np.sin(2 * np.pi * 5 * t), -0.3 * np.sin(2 * np.pi * 8 * t)
    F = np.fft.fft2(IMG * 16 / 255)                      # 0-16 in 8-bit-level units
    fr = np.array([np.real(np.fft.ifft2(ndimage.fourier_shift(F, (b, a))))[180:340, 160:360]
                   for a, b in zip(du, dv)])
    vals = np.clip(np.rint(fr * 4095 / 255), 0, 4095).astype(np.uint16)
    _, cih = pyMRAW.save_mraw(vals << 4, str(tmp_path / "low.cih"), bit_depth=16,
                              info_dict={"EffectiveBit Side": "Higher",
                                         "Record Rate(fps)": 120})
    pts = np.array([[100.3, 80.6], [140.0, 100.0]])
    ds = track_subsets(cih, pts, ["A", "B"], subset=31, progress=False)
    with VideoReader(cih) as r:                          # uint8: rounded to 8-bit levels
        assert r.bit_depth == 12
        m8 = match_subsets(iter(r), pts, ["A", "B"], subset=31)
    truth = np.c_[du - du[0], dv - dv[0]][:, None, :]
    e_full = np.sqrt(np.mean((ds.displacement_px.values - truth) ** 2, axis=(0, 1)))
    e_8bit = np.sqrt(np.mean((m8.displacement - truth) ** 2, axis=(0, 1)))
    assert (e_full < 0.02).all(), e_full
    assert (e_full < 0.3 * e_8bit).all(), (e_full, e_8bit)


def test_a_subset_problem_is_one_line_at_the_track_command(tmp_path, capsys):
    """A DICError is a TrackingError: the track command prints it as one line."""
    from trussnb.io.video import VideoWriter
    from trussnb.run.cli import main

    img = np.clip(IMG[100:160, 100:180], 0, 255)
    img[:, :40] = 128.0                                  # a flat, textureless half
    with VideoWriter(tmp_path / "v.avi", 120.0, (80, 60), codec="ffv1") as vw:
        for _ in range(3):
            vw.write(np.rint(img).astype(np.uint8))
    for (u, v), what in (((20, 30), "point A: the subset at (20.0, 30.0) has no texture"),
                         ((60, 2), "point A: the 21×21 px subset at (60.0, 2.0) leaves the "
                                   "80×60 frame")):
        (tmp_path / "p.csv").write_text(f"label,u,v\nA,{u},{v}\n")
        with warnings.catch_warnings():
            warnings.simplefilter("error")                  # no warning either
            rc = main(["track", str(tmp_path / "v.avi"), str(tmp_path / "p.csv"), "--out",
                       str(tmp_path / "o.nc"), "--detector", "DIC", "--roi", "21", "--quiet"])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith(f"error: {what}") and err.count("\n") == 1, err


def test_dic_reads_an_array_at_a_given_rate_and_frame_range():
    """Frames from Python (an array, with its rate) and a frame range, as the KLT takes
    them: the subset follows the known sub-pixel motion of the frames asked for."""
    from trussnb.stages.video_tracking import track_subsets

    rng = np.random.default_rng(5)
    tex = ndimage.gaussian_filter(rng.standard_normal((140, 180)), 1.5)
    tex = 128 + 50 * tex / tex.std()
    shift = 0.05 * np.arange(40)
    frames = np.stack([ndimage.shift(tex, (0.0, s), order=3, mode="nearest")
                       for s in shift]).round().clip(0, 255).astype(np.uint8)
    ds = track_subsets(frames, np.array([[90.0, 70.0]]), ["A"], subset=31, progress=False,
                       fps=200.0, frames="10:30")
    assert ds.sizes["time"] == 20 and ds.attrs["fps"] == 200.0
    u = ds.displacement_px.sel(point="A", axis="u").values
    np.testing.assert_allclose(u, shift[10:30] - shift[10], atol=0.01)

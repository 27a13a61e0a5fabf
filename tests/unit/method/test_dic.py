"""The subset tracker (issue 16, item 6): IC-GN on ZNSSD against known warps of a real texture."""
import numpy as np
import pytest
from scipy import ndimage
from skimage import data

from trussnb.method.dic import DICError, ReferenceSubset, match_subset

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
    with pytest.raises(DICError, match="leaves the"):
        ReferenceSubset(IMG, (5, 250), 21)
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

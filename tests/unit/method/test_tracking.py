"""KLT tracking and its filters on image sequences made here (not by the renderer)."""
import numpy as np
import pytest
from scipy import ndimage

from trussnb.io import conventions as cv
from trussnb.io.video import VideoError, VideoWriter
from trussnb.stages.track import apply_rotation_factor
from trussnb.stages.video_tracking import track_video
from trussnb.method.tracking import TrackingError, rmse_band_filter, svd_similarity
from trussnb.stages.track import track_points_file, tracking_settings

S0 = tracking_settings(None, 1920)  # the schema's defaults, unscaled


def _texture(shape, seed, sigma=1.6):
    rng = np.random.default_rng(seed)
    t = ndimage.gaussian_filter(rng.standard_normal(shape), sigma)
    return 128 + 60 * t / t.std()


def _fourier_shift(img, du, dv):
    """Exact sub-pixel shift of a (periodic, band-limited) image."""
    F = np.fft.fft2(img)
    ky = np.fft.fftfreq(img.shape[0])[:, None]
    kx = np.fft.fftfreq(img.shape[1])[None, :]
    return np.real(np.fft.ifft2(F * np.exp(-2j * np.pi * (kx * du + ky * dv))))


def _write(path, frames):
    h, w = frames[0].shape
    with VideoWriter(path, 120.0, (w, h), codec="ffv1") as vw:
        for f in frames:
            vw.write(np.clip(np.rint(f), 0, 255).astype(np.uint8))
    return path


def test_known_subpixel_motion_recovered(tmp_path):
    base = _texture((160, 200), 0)
    t = np.arange(40) / 120
    du = 0.8 * np.sin(2 * np.pi * 3 * t)
    dv = 0.5 * np.sin(2 * np.pi * 7 * t + 0.4)
    frames = [_fourier_shift(base, a, b) for a, b in zip(du, dv)]
    video = _write(tmp_path / "v.avi", frames)
    ds = track_video(video, np.array([[100.0, 80.0]]), ["P"], progress=False,
                     settings=tracking_settings(None, 1920, roi_size=61, rmse_filter=False, svd_filter=False))
    d = ds.displacement_px.sel(point="P").values
    err = d - (np.c_[du, dv] - [du[0], dv[0]])
    # 8-bit quantisation (σ ≈ 0.29 grey levels) limits each track; their mean is better
    assert np.sqrt(np.mean(err**2)) < 0.02
    assert ds.sizes["time"] == 40 and ds.time.values[1] == pytest.approx(1 / 120)


def test_filters_drop_background_and_second_layer(tmp_path):
    """One ROI: the middle band, most of the ROI, moves (the member); a thin top
    band is static background, a thin bottom band a second layer (the far
    plane) moving differently."""
    H, W = 120, 120
    t = np.arange(60) / 120
    main = np.c_[0.0 * t, 1.2 * np.sin(2 * np.pi * 4 * t)]
    other = np.c_[0.9 * np.sin(2 * np.pi * 11 * t), 0.3 * np.cos(2 * np.pi * 9 * t)]
    a, b, c = _texture((H, W), 1), _texture((H, W), 2), _texture((H, W), 3)
    rows = np.arange(H)[:, None]
    frames = []
    for k in range(len(t)):
        img = np.where(rows < 34, a, _fourier_shift(b, *main[k]))          # static on top
        img = np.where(rows >= 88, _fourier_shift(c, *other[k]), img)      # other layer below
        frames.append(img)
    video = _write(tmp_path / "layers.avi", frames)
    center = np.array([[60.0, 56.0]])
    s = dict(roi_size=77, max_features=80, min_distance=3.0, win_size=15)
    raw = track_video(video, center, ["N"], progress=False,
                      settings=tracking_settings(None, 1920, rmse_filter=False, svd_filter=False,
                                                static_filter=False, **s))
    filt = track_video(video, center, ["N"], progress=False, settings=tracking_settings(None, 1920, **s))
    v0 = raw.track.values[0, :, 1]
    in_main = (v0 > 38) & (v0 < 84)              # away from the band edges
    outside = (v0 < 30) | (v0 > 92)
    assert in_main.sum() >= 5 and outside.sum() >= 5
    kept = filt.kept.values.astype(bool)
    assert not kept[outside].any()                # background and second layer removed
    assert kept[in_main].mean() > 0.3             # the member's features survive
    err = lambda ds: np.sqrt(np.mean((ds.displacement_px.values[:, 0] - main) ** 2))  # noqa
    assert err(filt) < 0.3 * err(raw)
    assert err(filt) < 0.1    # features straddling a band edge see both motions


def test_lost_track_does_not_change_the_mean_of_the_others(tmp_path):
    base = _texture((140, 140), 4)
    t = np.arange(30) / 120
    dv = 0.6 * np.sin(2 * np.pi * 5 * t)
    frames = [_fourier_shift(base, 0.0, v) for v in dv]
    # a patch that vanishes at frame 15 (occlusion): its features get lost
    for k in range(15, 30):
        frames[k][20:50, 20:50] = 128.0
    video = _write(tmp_path / "lost.avi", frames)
    s = tracking_settings(None, 1920, roi_size=111, rmse_filter=False, svd_filter=False, max_features=80)
    ds = track_video(video, np.array([[70.0, 70.0]]), ["P"], progress=False, settings=s)
    lost = ds.dropped_by.values == "lost"
    assert lost.any()
    T = ds.track.values
    ok = ~lost
    expected = np.mean(T[:, ok] - T[0, ok], axis=1)
    np.testing.assert_allclose(ds.displacement_px.values[:, 0], expected, atol=1e-6)
    assert np.sqrt(np.mean((expected[:, 1] - dv) ** 2)) < 0.03


def test_eq7_and_eq9_by_hand():
    t = np.linspace(0, 1, 50)
    base = np.sin(2 * np.pi * 3 * t)
    d = np.zeros((50, 5, 2))
    for i, a in enumerate([1.0, 1.02, 0.98, 1.0, 3.0]):
        d[:, i, 1] = a * base
    d[:, 3, 1] += 0.3 * np.cos(2 * np.pi * 13 * t)   # shape differs
    g = svd_similarity(d)
    assert np.all(np.abs(g[[0, 1, 2, 4]]) > 0.99) and abs(g[3]) < 0.98
    R = np.sqrt(np.mean(np.sum((d - d.mean(1, keepdims=True)) ** 2, 2), 0))
    band = (R > R.mean() - R.std(ddof=1)) & (R < R.mean() + R.std(ddof=1))
    np.testing.assert_array_equal(rmse_band_filter(d, two_sided=True), band)
    np.testing.assert_array_equal(rmse_band_filter(d), R < R.mean() + R.std(ddof=1))
    assert not band[4] and rmse_band_filter(d)[[0, 1, 2, 3]].all()


def test_bad_inputs(tmp_path):
    with pytest.raises(VideoError, match="not found"):
        track_video(tmp_path / "none.avi", np.array([[5.0, 5.0]]), ["A"], settings=S0, progress=False)
    one = _write(tmp_path / "one.avi", [_texture((60, 60), 5)])
    with pytest.raises(VideoError, match="one frame"):
        track_video(one, np.array([[30.0, 30.0]]), ["A"], settings=S0, progress=False)
    tex = _texture((60, 80), 6)
    frames = [_fourier_shift(tex, 0.3 * k, 0.0) for k in range(3)]   # three different frames
    for f in frames:
        f[:, :30] = 128.0                          # flat: no feature on the left
    vid = _write(tmp_path / "three.avi", frames)
    with pytest.raises(TrackingError, match="point B .*outside"):
        track_video(vid, np.array([[30.0, 30.0], [95.0, 10.0]]), ["A", "B"], settings=S0,
                    progress=False)
    # a ROI reaching beyond the frame is clipped; refused when too little is inside
    with pytest.warns(UserWarning, match=r"the 41×41 px ROI of point C reaches beyond the "
                                         r"80×60 frame; it is clipped to \(0, 10\)–\(26, 51\)"):
        track_video(vid, np.array([[5.0, 30.0]]), ["C"], settings=S0, progress=False)
    with pytest.raises(TrackingError, match=r"the 11×11 px ROI of point C at \(0\.4, 30\.0\) "
                                            r"is partly outside the 80×60 frame and only 6×11 px"):
        track_video(vid, np.array([[0.4, 30.0]]), ["C"], progress=False,
                    settings=tracking_settings(None, 1920, roi_size=11))
    with pytest.warns(UserWarning, match="no feature found in the ROI of point D"):
        ds = track_video(vid, np.array([[14.0, 30.0], [55.0, 30.0]]), ["D", "E"],
                         settings=tracking_settings(None, 1920, roi_size=21), progress=False)
    assert np.isnan(ds.displacement_px.sel(point="D")).all()
    assert np.isfinite(ds.displacement_px.sel(point="E")).all()


def test_user_video_in_one_call_writes_the_documented_dataset(tmp_path):
    # 640 px wide: the schema's default sizes (px of a 1920-wide image) scale to a 15 px ROI
    base = _texture((100, 640), 7)
    frames = [_fourier_shift(base, 0.3 * k, 0.0) for k in range(5)]
    vid = _write(tmp_path / "mine.avi", frames)
    pts = tmp_path / "points.csv"
    pts.write_text("label,u,v,comment\nleft,200,50,first\nright,440,50,second\n")
    track_points_file(vid, pts, tmp_path / "out.nc", progress=False)
    back = cv.open_dataset(tmp_path / "out.nc")
    assert back.displacement_px.dims == ("time", "point", "axis")
    assert list(back.axis.values) == ["u", "v"] and list(back.point.values) == ["left", "right"]
    np.testing.assert_allclose(back.displacement_px.values[:, :, 0],
                               np.c_[0.3 * np.arange(5), 0.3 * np.arange(5)], atol=0.03)
    np.testing.assert_allclose(back.displacement_px.values[0], 0.0)
    assert back.time.values[-1] == pytest.approx(4 / 120)


def test_eq1_rotation_factor_divides_the_response():
    import xarray as xr

    t = np.arange(50)
    r = 1 + 0.01 * np.sin(t / 5)                       # y'/y of the station
    bottom = np.c_[100 + 0 * t, 200 + 0.0 * t]
    top = np.c_[100 + 0 * t, 200 - 80 * r]             # the member's image height scales
    disp = np.stack([bottom - bottom[0], top - top[0]], axis=1).astype(float)
    ds = xr.Dataset({"displacement_px": (("time", "point", "axis"), disp),
                     "reference_uv": (("point", "axis"), np.array([bottom[0], top[0]], float))},
                    coords={"point": ["S1", "S9"], "axis": ["u", "v"]})
    out = apply_rotation_factor(ds, [("S1", "S9")])
    np.testing.assert_allclose(out.rotation_factor.sel(point="S9").values, r / r[0])
    np.testing.assert_allclose(out.displacement_px.values, disp / (r / r[0])[:, None, None])


def test_a_users_roi_rectangle_replaces_the_square(tmp_path):
    """A point on the edge of a moving member: the square ROI centred on it also holds
    the static background above, so its unfiltered mean is pulled towards zero; the
    user's ROI rectangle (the picking widget's) over the member alone recovers the
    member's motion, and every feature lies inside it."""
    H, W = 120, 160
    t = np.arange(40) / 120
    dv = 1.0 * np.sin(2 * np.pi * 4 * t)
    back, member = _texture((H, W), 5), _texture((H, W), 6)
    rows = np.arange(H)[:, None]
    frames = [np.where(rows < 50, back, _fourier_shift(member, 0.0, v)) for v in dv]
    video = _write(tmp_path / "edge.avi", frames)
    s = tracking_settings(None, 1920, roi_size=61, rmse_filter=False, svd_filter=False,
                          max_features=60, min_distance=3.0, win_size=11)
    at = np.array([[80.0, 56.0]])                    # 6 px below the member's edge
    square = track_video(video, at, ["P"], progress=False, settings=s)
    roi = (50.0, 58.0, 110.0, 100.0)                 # u0, v0, u1, v1: the member only
    own = track_video(video, at, ["P"], progress=False, settings=s, rois={"P": roi})
    f0 = own.track.values[0]
    # detected inside the rectangle; cornerSubPix's 7×7 window may move one 3 px out
    tol = 3.0
    assert np.all((f0[:, 0] >= roi[0] - tol) & (f0[:, 0] <= roi[2] + tol)
                  & (f0[:, 1] >= roi[1] - tol) & (f0[:, 1] <= roi[3] + tol)), f0
    # noise-free 8-bit frames at the sine's turning points are identical to the one
    # before: skipped as repeats (NaN), 3 of 40; the error is over the frames measured
    err = lambda ds: np.sqrt(np.nanmean((ds.displacement_px.values[:, 0, 1] - (dv - dv[0])) ** 2))  # noqa
    assert own.frame_status.values.tolist().count("repeated") <= 4
    assert err(own) < 0.03
    assert err(square) > 5 * err(own)               # the background's features pull it
    assert "rois" in own.attrs and "rois" not in square.attrs
    with pytest.warns(UserWarning, match=r"clipped to \(50, 58\)–\(160, 100\)"):
        track_video(video, at, ["P"], progress=False, settings=s,
                    rois={"P": (50.0, 58.0, 200.0, 100.0)})
    with pytest.raises(TrackingError, match=r"partly outside the 160×120 frame and only 5×42"):
        track_video(video, np.array([[157.0, 80.0]]), ["P"], progress=False, settings=s,
                    rois={"P": (155.0, 58.0, 200.0, 100.0)})


def _noisy_video(path, frames, seed=0, sigma=1.5):
    """Frames with a camera's white noise (σ 1.5 levels, the renderer's default)."""
    rng = np.random.default_rng(seed)
    return _write(path, [f + sigma * rng.standard_normal(f.shape) for f in frames])


def test_points_survive_a_white_frame_and_repeated_frames(tmp_path):
    """Three points on a moving texture (σ 1.5 levels of noise). The same recording
    with its frame 20 white and one frame in ten a copy of the one before (a camera
    filling in dropped frames): every point stays measured in ≥ 95 % of the frames
    tracked, the white and the copied frames are named and skipped, and the error
    elsewhere is unchanged within 5 %."""
    n = 80
    t = np.arange(n) / 120
    motion = np.c_[0.8 * np.sin(2 * np.pi * 3 * t), 0.6 * np.sin(2 * np.pi * 5 * t + 0.4)]
    tex = _texture((120, 160), 7)
    clean = [_fourier_shift(tex, *m) for m in motion]
    rng = np.random.default_rng(1)
    noisy = [f + 1.5 * rng.standard_normal(f.shape) for f in clean]
    bad = [f.copy() for f in noisy]
    bad[20] = np.full_like(bad[20], 255.0)
    copies = list(range(5, n, 10))                 # 10 % of the frames: a copy of the last
    for k in copies:
        bad[k] = bad[k - 1].copy()
    good_v, bad_v = _write(tmp_path / "good.avi", noisy), _write(tmp_path / "bad.avi", bad)
    pts = np.array([[50.0, 50.0], [100.0, 60.0], [80.0, 80.0]])
    s = tracking_settings(None, 1920, roi_size=31, win_size=15)
    a = track_video(good_v, pts, ["A", "B", "C"], settings=s, progress=False)
    b = track_video(bad_v, pts, ["A", "B", "C"], settings=s, progress=False)
    assert (b.valid_fraction.values >= 0.95).all(), b.valid_fraction.values
    status = b.frame_status.values
    assert status[20] == "blank" and all(status[k] == "repeated" for k in copies)
    assert b.attrs["frames_skipped_blank"] == 1
    assert b.attrs["frames_skipped_repeated"] == len(copies)
    assert np.isnan(b.displacement_px.values[[20] + copies]).all()
    used = np.flatnonzero(status == "")
    truth = motion - motion[0]
    for k in range(3):
        ea = np.sqrt(np.mean((a.displacement_px.values[used, k] - truth[used]) ** 2))
        eb = np.sqrt(np.mean((b.displacement_px.values[used, k] - truth[used]) ** 2))
        assert ea < 0.05 and eb == pytest.approx(ea, rel=0.05), (k, ea, eb)


def test_a_horizontal_edge_gives_v_and_marks_u(tmp_path):
    """A horizontal edge (a beam seen side-on) moving diagonally: the structure tensor
    names u undetermined (NaN, a warning), and v follows the known motion to 0.01 px."""
    n = 60
    t = np.arange(n) / 120
    dv = 0.7 * np.sin(2 * np.pi * 4 * t)
    du = 2.0 * np.sin(2 * np.pi * 2 * t)           # along the edge: invisible
    rows = np.arange(96)[:, None] + np.zeros((1, 128))

    def edge(shift):
        return 70 + 120 / (1 + np.exp(-(rows - 48 - shift) / 1.5))
    frames = [edge(v) for v in dv]                 # the same image for any u
    video = _noisy_video(tmp_path / "edge.avi", frames, sigma=0.5)
    s = tracking_settings(None, 1920, roi_size=31, win_size=21, quality_level=0.001,
                          min_distance=3.0)
    with pytest.warns(UserWarning, match="point E is an edge .*along u .*not determined"):
        ds = track_video(video, np.array([[64.0, 48.0]]), ["E"], settings=s, progress=False)
    assert ds.determined.sel(point="E").values.tolist() == [False, True]
    assert np.isnan(ds.displacement_px.sel(point="E", axis="u").values).all()
    v = ds.displacement_px.sel(point="E", axis="v").values
    assert ds.valid_fraction.values[0] >= 0.95
    assert np.sqrt(np.nanmean((v - (dv - dv[0])) ** 2)) < 0.01
    assert du.std() > 1.0                          # (the motion along the edge was large)


def _swapped_texture_frames(n=120, seed=5):
    """A texture moving by a known motion whose left half is replaced by another at
    frame 40 and its right half at frame 80 (the object's look changes, its motion
    does not): every feature of frame 0 is dead by frame 80."""
    rng = np.random.default_rng(seed)
    N = 128
    A, B = _texture((N, N), seed + 1), _texture((N, N), seed + 2)
    AB = ndimage.gaussian_filter(np.where(np.arange(N)[None, :] < N // 2, B, A), 0.7)
    t = np.arange(n)
    d = np.c_[1.5 * np.sin(2 * np.pi * t / 40), 1.0 * np.sin(2 * np.pi * t / 30)]
    frames = []
    for k in range(n):
        img = _fourier_shift(A if k < 40 else AB if k < 80 else B, *d[k])
        img = img + rng.normal(0.0, 1.0, img.shape)
        frames.append(np.clip(np.rint(img), 0, 255).astype(np.uint8)[24:104, 24:104])
    return frames, d - d[0]


def test_features_detected_anew_where_the_texture_changes():
    """Re-detection (tracking.redetect): the point stays measured through both changes
    (without it, NaN after frame 80), and the joins add no step: the error stays
    below 0.02 px (a twentieth of the forward–backward limit that bounds a kept
    feature's error; before the first change it is 0.005 px)."""
    from trussnb.method.tracking import track_frames
    frames, truth = _swapped_texture_frames()
    s = tracking_settings(None, 1920, roi_size=41, max_features=60)
    on = track_frames(frames, [[40.0, 40.0]], ["P"], settings=s)
    off = track_frames(frames, [[40.0, 40.0]], ["P"],
                       settings=tracking_settings(None, 1920, roi_size=41, max_features=60,
                                                  redetect=False))
    assert off.valid_fraction[0] < 0.7 and np.isnan(off.displacement[85:, 0]).all()
    assert on.valid_fraction[0] >= 0.95 and on.redetections[0] >= 2
    assert set(np.unique(on.keyframe)) >= {0}
    err = on.displacement[1:, 0] - truth[1:]
    assert np.sqrt(np.mean(err ** 2, axis=0)).max() < 0.02, np.sqrt(np.mean(err ** 2, axis=0))
    steps = [abs(err[k0:k0 + 10].mean(0) - err[k0 - 10:k0].mean(0)).max()
             for k0 in np.unique(on.keyframe[on.keyframe > 0])]
    assert max(steps) < 0.02, steps


def test_a_redetection_is_joined_on_its_overlap_by_hand():
    """filter_tracks on tracks made by hand: three features against frame 0 (one of them
    2 px off in the frames after the new key frame, as a feature on a changed texture
    can be while passing the forward–backward check) and four detected anew in frame
    25, where their displacement starts at 0. Joined, the point's displacement is the
    motion exactly."""
    from trussnb.method.tracking import filter_tracks
    n = 60
    truth = np.c_[np.sin(np.arange(n) / 5.0), 0.5 * np.cos(np.arange(n) / 7.0)]
    truth -= truth[0]
    old = np.array([[10.0, 10.0], [14.0, 12.0], [11.0, 17.0]])
    new = np.array([[30.0, 31.0], [33.0, 35.0], [36.0, 30.0], [31.0, 38.0]])
    T = np.full((n, 7, 2), np.nan)
    T[:30, :3] = old[None] + truth[:30, None]
    T[26:30, 2] += 2.0                              # on the changed texture: off, still "valid"
    T[25:, 3:] = new[None] + (truth[25:] - truth[25])[:, None]
    valid = np.isfinite(T[:, :, 0])
    s = tracking_settings(None, 1920, rmse_filter=False, svd_filter=False, static_filter=False)
    _, _, disp, _ = filter_tracks(T, np.zeros(7, int), valid, ["P"], s,
                               keyframe=np.r_[0, 0, 0, 25, 25, 25, 25],
                               last_frame=np.r_[29, 29, 29, 59, 59, 59, 59],
                               replaced=np.r_[24, 24, 24, 59, 59, 59, 59])
    np.testing.assert_allclose(disp[:, 0], truth, atol=1e-12)


def test_redetection_changes_nothing_where_no_feature_is_lost():
    """On a clean moving texture no point loses half its features: the result is the
    same, bit for bit, with re-detection on and off (the synthetic worlds' numbers
    stay)."""
    from trussnb.method.tracking import track_frames
    base = _texture((120, 140), 11)
    t = np.arange(50) / 120
    frames = [np.clip(np.rint(_fourier_shift(base, 0.7 * np.sin(2 * np.pi * 3 * x),
                                             0.4 * np.cos(2 * np.pi * 5 * x))), 0, 255)
              .astype(np.uint8) for x in t]
    pts = [[50.0, 50.0], [90.0, 70.0]]
    a = track_frames(frames, pts, ["A", "B"], settings=tracking_settings(None, 1920))
    b = track_frames(frames, pts, ["A", "B"],
                     settings=tracking_settings(None, 1920, redetect=False))
    assert a.redetections.tolist() == [0, 0]
    assert np.array_equal(a.displacement, b.displacement, equal_nan=True)
    assert np.array_equal(a.track, b.track, equal_nan=True)


def test_noise_level_and_lk_variance_against_their_analytic_values():
    """The video's noise from frame differences: white noise of σ = 2 levels on a
    static texture is measured as 2 (within 5 %; 8-bit rounding adds 1/12 level²).
    A feature's variance per unit noise at the centre of a bowl a(u − u₀)² + b(v − v₀)²
    (gradients 2a(u − u₀), 2b(v − v₀), exact by central differences; no cross term
    over a symmetric window) is 1 / (4a² · 11 · Σk²) for u over an 11 × 11 window,
    k = −5 … 5, and the same with b for v."""
    from trussnb.method.tracking import _frame_difference, lk_variance, noise_level
    rng = np.random.default_rng(4)
    base = _texture((200, 240), 9)
    frames = [np.clip(np.rint(base + rng.normal(0, 2.0, base.shape)), 0, 255) for _ in range(6)]
    sigma = noise_level([_frame_difference(b, a) for a, b in zip(frames, frames[1:])])
    assert sigma == pytest.approx(np.sqrt(4.0 + 1 / 12), rel=0.05)
    yy, xx = np.mgrid[0:60, 0:60]
    a, b = 0.5, 0.2
    bowl = a * (xx - 30.0) ** 2 + b * (yy - 30.0) ** 2
    var = lk_variance(bowl, np.array([[30.0, 30.0]]), 11)
    k2 = 11 * np.sum(np.arange(-5, 6) ** 2)
    np.testing.assert_allclose(var[0], [1 / (4 * a * a * k2), 1 / (4 * b * b * k2)], rtol=1e-9)


def test_the_inverse_variance_mean_beats_the_plain_mean_where_features_differ():
    """A ROI whose left half has ten times the contrast of its right half, noise σ 3
    levels: weighting each feature by its predicted inverse variance (tracking.weighted)
    lowers the point's error against the known motion (pooled over three seeds and
    both axes, by more than 10 %), and its predicted standard error is smaller than
    the plain mean's."""
    from trussnb.method.tracking import track_frames
    plain, weighted, se = [], [], {}
    for seed in range(3):
        rng = np.random.default_rng(seed)
        tex = ndimage.gaussian_filter(rng.normal(size=(96, 96)), 1.5)
        tex /= tex.std()
        contrast = np.where(np.arange(96)[None, :] < 48, 60.0, 6.0)
        t = np.arange(80)
        d = np.c_[0.6 * np.sin(2 * np.pi * t / 23), 0.4 * np.sin(2 * np.pi * t / 17)]
        frames = [np.clip(np.rint(128 + contrast * _fourier_shift(tex, *d[k])
                                  + rng.normal(0, 3.0, (96, 96))), 0, 255).astype(np.uint8)
                  for k in range(len(t))]
        for w, out in ((False, plain), (True, weighted)):
            s = tracking_settings(None, 1920, roi_size=61, max_features=80, quality_level=0.001,
                                  weighted=w, rmse_filter=False, svd_filter=False)
            r = track_frames(frames, [[48.0, 48.0]], ["P"], settings=s)
            out.append(r.displacement[1:, 0] - (d[1:] - d[0]))
            se[w] = np.median(r.standard_error[1:, 0])
            assert r.noise_level == pytest.approx(3.0, rel=0.1)
    rms = lambda e: np.sqrt(np.mean(np.concatenate(e) ** 2))  # noqa: E731
    assert rms(weighted) < 0.9 * rms(plain), (rms(weighted), rms(plain))
    assert se[True] < se[False]

"""Rolling-shutter row times (issue 16, item 3): the fractional delay, and a video made here
whose rows are exposed one after another, tracked and moved back to the frames' stamps."""
import numpy as np
import pytest
from scipy import ndimage

from trussnb.io.video import VideoWriter
from trussnb.method.timing import fractional_delay, row_delays, to_frame_clock
from trussnb.stages.track import track_points_file, tracking_settings

FS = 120.0


def _modes(t):
    """Three modes of the field truss's range (8, 26, 53 Hz), the highest at 0.44 fs."""
    f = np.array([8.1, 26.3, 52.7])
    a = np.array([1.0, 0.3, 0.1])
    return (a * np.sin(2 * np.pi * f * np.asarray(t)[:, None] + [0.3, 1.0, 2.0])).sum(1)


@pytest.mark.parametrize("delay_s", [0.0015, 0.003, 0.0066])
def test_the_fractional_delay_is_exact_for_a_band_limited_series(delay_s):
    t = np.arange(1440) / FS
    late = _modes(t + delay_s)                    # samples taken delay_s after the stamps
    back = fractional_delay(late, delay_s * FS)
    err = back - _modes(t)
    raw = (late - _modes(t)).std()
    assert err[60:-60].std() < 1e-3 * raw        # away from the ends: the phase correction
    assert err.std() < 0.05 * raw                # the ends (mirrored) cost a little


def test_row_delays_follow_the_readout_model():
    np.testing.assert_allclose(row_delays([0, 540, 1080], 0.006, 1080), [0, 0.003, 0.006])
    with pytest.raises(ValueError, match="non-negative"):
        row_delays([1.0], -0.001, 1080)
    d = np.zeros((50, 2, 2))
    out, delay = to_frame_clock(d, np.array([[10.0, 0.0], [10.0, 900.0]]), FS, 0.006, 1080)
    np.testing.assert_allclose(delay, [0.0, 0.005])
    with pytest.raises(ValueError, match="must be"):
        to_frame_clock(np.zeros((50, 3, 2)), np.zeros((2, 2)), FS, 0.006, 1080)


H_, W_, N, READOUT, BANDS = 240, 160, 120, 0.006, 48
TOP, BOTTOM = (80.0, 40.0), (80.0, 200.0)


def _motion(t):
    """Image motion [px] of the whole scene: an 8 Hz and a 21 Hz sway in u, a 13 Hz in v."""
    t = np.asarray(t, float)
    return np.c_[0.8 * np.sin(2 * np.pi * 8 * t) + 0.3 * np.sin(2 * np.pi * 21 * t + 1),
                 0.5 * np.sin(2 * np.pi * 13 * t + 0.4)]


@pytest.fixture(scope="module")
def rolling(tmp_path_factory):
    """Frame k stamped k / FS; its row band b shows the scene moved as at the band's
    instant t_k + READOUT · (band centre) / H."""
    d = tmp_path_factory.mktemp("rs")
    rng = np.random.default_rng(11)
    scene = ndimage.gaussian_filter(rng.normal(128, 50, (H_, W_)), 1.8)
    rows = H_ // BANDS
    with VideoWriter(d / "rs.avi", FS, (W_, H_), codec="ffv1") as vw:
        for k in range(N):
            img = np.empty((H_, W_))
            for b in range(BANDS):
                t = k / FS + READOUT * (b * rows + 0.5 * (rows - 1)) / H_
                sh = _motion([t])[0]
                img[b * rows:(b + 1) * rows] = ndimage.shift(
                    scene, sh[::-1], order=3, mode="reflect")[b * rows:(b + 1) * rows]
            vw.write(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    (d / "points.csv").write_text(f"label,u,v\nT,{TOP[0]},{TOP[1]}\nB,{BOTTOM[0]},{BOTTOM[1]}\n")
    return d


@pytest.mark.slow
def test_tracked_rows_are_late_by_the_readout_and_come_back_to_the_stamps(rolling):
    s = tracking_settings(None, 1920, roi_size=31, win_size=15, rmse_filter=False,
                          svd_filter=False)
    raw = track_points_file(rolling / "rs.avi", rolling / "points.csv", settings=s,
                            progress=False)
    fixed = track_points_file(rolling / "rs.avi", rolling / "points.csv", settings=s,
                              progress=False, readout_s=READOUT)
    t = np.arange(N) / FS
    true = _motion(t) - _motion(t[:1])
    for label, (_, v) in (("T", TOP), ("B", BOTTOM)):
        late = true if v == 0 else _motion(t + READOUT * v / H_) - _motion([READOUT * v / H_])
        e_raw = raw.displacement_px.sel(point=label).values - true
        e_fix = fixed.displacement_px.sel(point=label).values - true
        inner = slice(6, -6)
        # the raw track is the motion at the row's instant (the tracker's own error aside)
        assert np.std(raw.displacement_px.sel(point=label).values[inner] - late[inner], 0).max() < 0.03
        # moved to the stamps: the row delay is gone, to the tracker's error
        assert np.std(e_fix[inner], 0).max() < 0.03, (label, np.std(e_fix[inner], 0),
                                                     np.std(e_raw[inner], 0))
        assert float(fixed.sample_delay_s.sel(point=label)) == pytest.approx(READOUT * v / H_,
                                                                            abs=1e-5)
    # the bottom point is 5 ms late: its raw error is several times the corrected one
    e_raw_b = raw.displacement_px.sel(point="B").values - true
    e_fix_b = fixed.displacement_px.sel(point="B").values - true
    assert np.std(e_raw_b[6:-6], 0).min() > 4 * np.std(e_fix_b[6:-6], 0).max()
    np.testing.assert_allclose(fixed.displacement_px_row_time.values, raw.displacement_px.values)

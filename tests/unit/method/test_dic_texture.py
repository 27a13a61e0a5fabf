"""Periodic subsets are named and down-weighted; the translation shape function recovers a known sub-pixel shift of a
band-limited texture within its predicted, noise-derived standard error."""
import warnings

import numpy as np
import pytest
from scipy import ndimage

from trussnb.method.dic import (PERIODIC_WEIGHT, TRACK_SHAPE, ReferenceSubset, match_subsets,
                                subset_periodicity)

N = 160


def _speckle(seed, sigma=1.5, n=N):
    sp = ndimage.gaussian_filter(np.random.default_rng(seed).normal(0, 1, (n, n)), sigma)
    return 128 + 40 * sp / sp.std()


def _grating(px, py, n=N, seed=0):
    """A checker-like grating repeating every (px, py) px, with a faint speckle."""
    y, x = np.mgrid[:n, :n]
    g = 128 + 50 * np.sin(2 * np.pi * x / px) * np.sin(2 * np.pi * y / py)
    return g + 0.1 * (_speckle(seed, n=n) - 128)


def _shift(img, du, dv):
    """Exact (Fourier) shift of a periodic-safe image by (du, dv) px."""
    return np.real(np.fft.ifft2(ndimage.fourier_shift(np.fft.fft2(img), (dv, du))))


@pytest.mark.parametrize("period", [(4, 5), (6, 7)])
def test_a_periodic_grating_is_named_and_down_weighted(period):
    img = _grating(*period)
    frames = [img, _shift(img, 0.3, -0.2)]
    with pytest.warns(UserWarning, match=r"periodic texture: the subset of G \(a twin at"):
        m = match_subsets(frames, [[80.0, 80.0]], ["G"], subset=31, shape=TRACK_SHAPE)
    assert m.periodic.tolist() == [True] and m.twin_zncc[0] > 0.9
    # the weight is PERIODIC_WEIGHT of the precision's inverse variance
    np.testing.assert_allclose(m.weight[0], PERIODIC_WEIGHT / np.mean(m.std_error[0] ** 2))
    q = subset_periodicity(ReferenceSubset(img, (80, 80), 31), img, 10)
    # the twin is one period away along an axis (or a diagonal of the checker)
    d = np.abs(q.twin_offset)
    assert any(np.allclose(d, t, atol=1) for t in [(period[0], 0), (0, period[1]),
                                                   (period[0] / 2, period[1] / 2),
                                                   (period[0], period[1])]), q.twin_offset


def test_a_random_speckle_and_a_photograph_are_not_periodic():
    from skimage import data

    photo = ndimage.gaussian_filter(data.camera().astype(float), 1.0)[150:310, 150:310]
    for img in (_speckle(3), photo):
        frames = [img, _shift(img, 0.3, -0.2)]
        with warnings.catch_warnings():
            warnings.simplefilter("error")                  # no periodic warning
            m = match_subsets(frames, [[80.0, 80.0], [60.0, 100.0]], ["A", "B"], subset=31,
                              shape=TRACK_SHAPE)
        assert not m.periodic.any() and (m.twin_zncc < 0.9).all()
        assert (m.weight > 0).all()


def test_a_known_subpixel_shift_is_recovered_within_its_predicted_standard_error():
    """16 independent trials: a band-limited speckle shifted by (0.37, -0.61) px, both
    frames with sensor noise σ = 2 grey levels. The errors' mean is within 3 standard
    errors of the mean of zero, and their spread matches the predicted standard error
    (from the gradients and the noise the residuals show) within a factor 1.6."""
    rng = np.random.default_rng(11)
    tex = _speckle(5)
    moved = _shift(tex, 0.37, -0.61)
    err, pred = [], []
    for _ in range(16):
        f0 = tex + rng.normal(0, 2.0, tex.shape)
        f1 = moved + rng.normal(0, 2.0, tex.shape)
        m = match_subsets([f0, f1], [[80.0, 80.0]], ["A"], subset=31, shape=TRACK_SHAPE)
        err.append(m.displacement[1, 0] - [0.37, -0.61])
        pred.append(m.std_error[0])
    err, pred = np.array(err), np.array(pred)
    sd = err.std(axis=0, ddof=1)
    assert (np.abs(err.mean(axis=0)) < 3 * pred.mean(axis=0) / 4).all(), (err.mean(0), pred)
    ratio = sd / pred.mean(axis=0)
    assert ((ratio > 1 / 1.6) & (ratio < 1.6)).all(), ratio


def test_translation_is_not_thrown_off_by_texture_at_one_side_of_the_subset():
    """Texture only in the left quarter of a 41 px subset (the rest flat, as beside a
    mortar line): the affine warp's gradients trade against the centre's translation
    and its error is several times the translation's, in the same noisy frames."""
    rng = np.random.default_rng(2)
    tex = _speckle(7)
    tex[:, 74:] = 128.0                                    # columns 60-73 of the subset
    tex = ndimage.gaussian_filter(tex, 0.7)
    moved = _shift(tex, 0.25, 0.4)
    e = {"affine": [], "translation": []}
    for _ in range(8):
        f0 = tex + rng.normal(0, 2.0, tex.shape)
        f1 = moved + rng.normal(0, 2.0, tex.shape)
        for shape in e:
            m = match_subsets([f0, f1], [[80.0, 80.0]], ["A"], subset=41, shape=shape)
            e[shape].append(m.displacement[1, 0] - [0.25, 0.4])
    rms = {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in e.items()}
    assert rms["translation"] < 0.02 and rms["affine"] > 2 * rms["translation"], rms


def test_the_stage_tracks_with_the_schemas_shape_and_stores_the_precision(tmp_path):
    """track_subsets on a video: the schema's shape function (translation), the
    periodic grating named in a warning and flagged, the speckle not, and each
    subset's predicted standard error stored; the speckle's shift is recovered within
    four of its predicted standard errors (plus the 8-bit rounding's share)."""
    from trussnb.io.video import VideoWriter
    from trussnb.stages.video_tracking import track_subsets

    img = np.hstack([_grating(5, 6, n=N), _speckle(3, n=N)])
    shifts = [(0.0, 0.0), (0.4, -0.3), (-0.25, 0.35), (0.1, 0.2)]
    video = tmp_path / "two.avi"
    with VideoWriter(video, 30.0, (2 * N, N), codec="ffv1") as vw:
        for du, dv in shifts:
            vw.write(np.clip(np.rint(_shift(img, du, dv)), 0, 255).astype(np.uint8))
    with pytest.warns(UserWarning, match=r"periodic texture: the subset of G "):
        ds = track_subsets(video, np.array([[80.0, 80.0], [N + 80.0, 80.0]]), ["G", "S"],
                           subset=31, progress=False)
    assert ds.attrs["shape"] == "translation"
    assert ds.periodic.values.tolist() == [True, False]
    se = ds.std_error.sel(point="S").values
    assert np.isfinite(se).all() and (se > 0).all()
    err = ds.displacement_px.sel(point="S").values - np.array(shifts)
    assert np.abs(err).max() < 4 * se.max() + 0.01, (err, se)

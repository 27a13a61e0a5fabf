"""Masked subsets and features: a moving textured band (a tube) over a static background.

The band's texture is a sum of sinusoids, so its image shifted by a sub-pixel
(du, dv) is exact; the background holds still. A subset holding both is pulled
towards zero (its gain below 1); over the band's pixels alone (the mask) it
measures the band's shift.
"""
import warnings

import numpy as np
import pytest

from trussnb.method.dic import DICError, ReferenceSubset, match_subset, match_subsets
from trussnb.method.tracking import TrackingSettings, detect_features
from scipy import ndimage

H = W = 96
TOP, BOTTOM = 34.0, 58.0          # the band's rows (edges, px)
SHIFT = (0.3, 0.4)                # (du, dv) [px]


def _texture(seed, x, y):
    rng = np.random.default_rng(seed)
    k = rng.uniform(0.25, 0.9, (24, 2)) * rng.choice([-1, 1], (24, 2))
    ph = rng.uniform(0, 2 * np.pi, 24)
    return 128 + 60 * np.mean([np.cos(a * x + b * y + p) for (a, b), p in zip(k, ph)],
                              axis=0) * 3


def _frame(du, dv):
    y, x = np.mgrid[0:H, 0:W].astype(float)
    # the band's coverage of each pixel (its edges move with it), anti-aliased
    cover = np.clip(np.minimum(y + 0.5 - (TOP + dv), (BOTTOM + dv) - (y - 0.5)), 0, 1)
    return cover * _texture(1, x - du, y - dv) + (1 - cover) * _texture(2, x, y)


def _band_mask(margin):
    m = np.zeros((H, W), bool)
    m[int(np.ceil(TOP + margin)):int(np.floor(BOTTOM - margin)) + 1] = True
    return m


def _match(ref, frame):
    return match_subset(ref, ndimage.spline_filter(frame, order=3)).p[[0, 3]]


def test_masked_subset_measures_the_band_the_whole_one_is_pulled_to_the_background():
    a, b = _frame(0, 0), _frame(*SHIFT)
    centre = (48, 46)                              # the subset straddles the band's edge
    whole = _match(ReferenceSubset(a, centre, 41, shape="translation"), b)
    masked = _match(ReferenceSubset(a, centre, 41, shape="translation",
                                    mask=_band_mask(2.0)), b)
    np.testing.assert_allclose(masked, SHIFT, atol=0.01)
    assert np.all(np.abs(whole - SHIFT) > 0.05)    # the background's share drags it to 0
    assert np.all(whole < np.array(SHIFT))


def test_masked_subset_keeps_only_the_masks_pixels():
    a = _frame(0, 0)
    ref = ReferenceSubset(a, (48, 46), 41, mask=_band_mask(2.0))
    # rows 36..56 of the subset's 26..66: 21 rows of 41 columns
    assert ref.pixels == 21 * 41 and ref.f.shape == (21 * 41,)
    assert ref.extent == (-20, 20, -20, 20)
    with pytest.raises(DICError, match="fewer than"):
        ReferenceSubset(a, (48, 10), 15, mask=_band_mask(2.0))


def test_match_subsets_takes_the_masks_by_label():
    frames = [_frame(0, 0), _frame(*SHIFT), _frame(2 * SHIFT[0], 2 * SHIFT[1])]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = match_subsets(frames, [[48, 46]], ["P"], subset=41, shape="translation",
                          masks={"P": _band_mask(2.0)})
    np.testing.assert_allclose(t.displacement[2, 0], 2 * np.array(SHIFT), atol=0.02)


def _settings():
    from trussnb.io.method_params import TrackingParams
    from trussnb.io.params import default_params

    return TrackingSettings.scaled(default_params(TrackingParams), 1.0, roi_size=41,
                                   detector="ME", max_features=60, min_distance=3)


def test_features_are_detected_on_the_mask_only():
    a = np.clip(_frame(0, 0), 0, 255).astype(np.uint8)
    mask = _band_mask(2.0)
    free, *_ = detect_features(a, np.array([[48.0, 46.0]]), ["P"], _settings())
    p0, owner, *_ = detect_features(a, np.array([[48.0, 46.0]]), ["P"], _settings(),
                                    masks={"P": mask})
    rows_free, rows = free[:, 0, 1], p0[:, 0, 1]
    assert np.any(rows_free < TOP) and len(rows) > 3
    # detected, and after the sub-pixel refinement still, on the mask's rows 36..56
    assert rows.min() >= TOP + 2 - 0.5 and rows.max() <= BOTTOM - 2 + 0.5
    assert np.all(owner == 0)

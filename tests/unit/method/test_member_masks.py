"""Member masks against a pinhole camera looking at tubes of known diameter and depth.

The expectations are the silhouette's own geometry: a tube of diameter D whose axis
is at depth Z and distance L from the camera's centre, seen across its axis,
spans f D L / Z² px (f D / Z on the optical axis), and the mask is that less the
margin on both sides, counted in whole pixels (so within a pixel in each column).
"""
import numpy as np
import pytest

from trussnb.method.distortion import distort_pixels
from trussnb.method.member_masks import (align_sensors, align_to_image, camera_centre,
                                         member_masks, projected_member, sensor_masks,
                                         silhouette_coverage)

F, CX, CY = 1000.0, 320.0, 240.0
K = np.array([[F, 0, CX], [0, F, CY], [0, 0, 1.0]])
P = K @ np.c_[np.eye(3), np.zeros(3)]          # camera at the origin, looking along +Z
D = 0.02
FULL = (0, 0, 640, 480)


def _columns(mask, cols):
    return np.array([mask[:, c].sum() for c in cols])


def test_camera_centre():
    C = np.array([0.3, -0.2, -1.5])
    P2 = K @ np.c_[np.eye(3), -C]
    np.testing.assert_allclose(camera_centre(P2), C, atol=1e-12)


@pytest.mark.parametrize("Z, margin", [(2.0, 1.0), (4.0, 0.5), (1.0, 2.0), (2.0, -1.5)])
def test_width_on_axis_is_fD_over_Z_less_twice_the_margin(Z, margin):
    # a horizontal tube through the optical axis, its axis at a sub-pixel row
    y = 0.37 * Z / F
    seg = [[[-0.05 * Z, y, Z], [0.05 * Z, y, Z]]]
    m = member_masks(P, seg, D, FULL, margin_px=margin)
    expect = F * D / Z - 2 * margin
    cols = np.arange(300, 341)
    counts = _columns(m, cols)
    assert np.all(np.abs(counts - expect) <= 1.0)
    rows = np.flatnonzero(m[:, 320])
    v0 = CY + 0.37                                 # the axis's row
    assert rows.min() > v0 - (F * D / Z / 2 - margin) and rows.max() < v0 + (F * D / Z / 2 - margin)


def test_mean_width_of_a_tilted_tube_is_exact():
    # tilted by slope s in the image: each column holds width·√(1 + s²) on average
    Z, margin, s = 2.0, 1.0, 0.1 * np.sqrt(2)   # an irrational slope: every phase
    seg = [[[-0.2, -0.2 * s + 0.001, Z], [0.2, 0.2 * s + 0.001, Z]]]
    m = member_masks(P, seg, D, FULL, margin_px=margin)
    width = F * D / Z - 2 * margin
    counts = _columns(m, np.arange(230, 411))      # well inside the ends
    assert abs(counts.mean() - width * np.sqrt(1 + s * s)) < 0.05


def test_off_axis_width_is_fDL_over_Z2():
    # a horizontal tube 1.5 m above the axis at depth 2 m: L = 2.5 m, the silhouette
    # between the tangent rays at atan(Y/Z) ± asin(r/L) spans 12.5 px, not f D / Z = 10
    Y, Z, margin = -0.15, 2.0, 1.0                 # (image rows grow with Y: above = −)
    L = np.hypot(Y, Z)
    phi, delta = np.arctan2(Y, Z), np.arcsin(D / 2 / L)
    lo, hi = CY + F * np.tan(phi - delta), CY + F * np.tan(phi + delta)
    seg = [[[-0.1, Y, Z], [0.1, Y, Z]]]
    m = member_masks(P, seg, D, FULL, margin_px=margin)
    rows = np.flatnonzero(m[:, 320])
    assert lo + margin < rows.min() <= lo + margin + 1
    assert hi - margin - 1 <= rows.max() < hi - margin
    assert abs(len(rows) - (hi - lo - 2 * margin)) <= 1


def test_a_receding_tube_narrows_as_f_D_over_its_depth():
    # from (−0.1, 0, 2) to (0.1, 0, 4): at each column its depth, its width f D / Z − 2 m
    A, B = np.array([-0.1, 0.0, 2.0]), np.array([0.1, 0.0, 4.0])
    margin = 0.5
    m = member_masks(P, [[A, B]], D, FULL, margin_px=margin)
    for u in (285, 295, 305, 315, 320):
        # solve cx + f X/Z = u on X = −0.1 + 0.2 s, Z = 2 + 2 s
        r = (u - CX) / F
        s = (0.1 + 2 * r) / (0.2 - 2 * r)
        Zu = 2 + 2 * s
        assert abs(m[:, u].sum() - (F * D / Zu - 2 * margin)) <= 1.0, u


def test_half_width_and_depth_at_the_ends():
    ends, h, w = projected_member(P, [-0.1, 0.0, 2.0], [0.1, 0.0, 4.0], D / 2)
    np.testing.assert_allclose(ends, [[CX - 50, CY], [CX + 25, CY]], atol=1e-9)
    np.testing.assert_allclose(h, [F * D / 2 / 2, F * D / 2 / 4], rtol=1e-4)
    np.testing.assert_allclose(w, [2.0, 4.0])


def test_a_member_in_front_occludes_one_behind_does_not():
    Z, margin = 2.0, 1.0
    own = [[-0.1, 0.0, Z], [0.1, 0.0, Z]]
    front = [[0.0, -0.1, 1.5], [0.0, 0.1, 1.5]]     # vertical, in front: 13.3 px wide
    behind = [[0.0, -0.1, 3.0], [0.0, 0.1, 3.0]]
    m = member_masks(P, [own, front], D, FULL, margin_px=margin, own=[True, False])
    reach = F * D / 1.5 / 2 + margin                  # its half-width grown by the margin
    cols = np.flatnonzero(m.any(0))
    assert not np.any(np.abs(cols - CX) < reach - 0.5)
    assert np.any(np.abs(cols - CX) < reach + 1.0)    # the own tube resumes right beside it
    m2 = member_masks(P, [own, behind], D, FULL, margin_px=margin, own=[True, False])
    alone = member_masks(P, [own], D, FULL, margin_px=margin)
    np.testing.assert_array_equal(m2, alone)


def test_the_lens_moves_the_mask_where_it_shows_the_tube():
    # a barrel lens: the mask follows the distorted image of the tube's axis
    coeffs = np.array([-0.2, 0.0, 0.0, 0.0, 0.0])
    Y, Z = 0.4, 2.0                                  # 200 px below the centre, bent by the lens
    seg = [[[-0.5, Y, Z], [0.5, Y, Z]]]
    m = member_masks(P, seg, D, FULL, margin_px=1.0, lens=(K, coeffs))
    for u in (100, 200, 320, 450, 550):
        rows = np.flatnonzero(m[:, u])
        # the axis's ideal point under this column: invert the lens along the line
        x = np.linspace(-0.5, 0.5, 20001)
        img = distort_pixels(np.c_[CX + F * x / Z, np.full_like(x, CY + F * Y / Z)], K, coeffs)
        k = np.argmin(np.abs(img[:, 0] - u))
        assert abs(rows.mean() - img[k, 1]) < 0.6, u
    plain = member_masks(P, seg, D, FULL, margin_px=1.0)
    assert abs(np.flatnonzero(m[:, 100]).mean() - np.flatnonzero(plain[:, 100]).mean()) > 3


def test_zero_lens_is_no_lens():
    seg = [[[-0.1, 0.01, 2.0], [0.1, 0.03, 2.0]]]
    a = member_masks(P, seg, D, FULL, margin_px=1.0)
    b = member_masks(P, seg, D, FULL, margin_px=1.0, lens=(K, np.zeros(5)))
    np.testing.assert_array_equal(a, b)


def test_sensor_masks_hold_the_members_at_the_node_only():
    # node 1 at the image centre; members 1-2 (right), 1-3 (down) meet there; 2-4 does not
    xyz = np.array([[0.0, 0.0, 2.0], [0.2, 0.0, 2.0], [0.0, 0.2, 2.0], [0.2, 0.2, 2.0]])
    conn = np.array([[1, 2], [1, 3], [2, 4]])
    masks = sensor_masks(P, xyz, conn, D, [1, 4], [[CX, CY], [CX + 100, CY + 100]],
                         ["S1", "S2"], (480, 640), half_size=20, margin_px=1.0)
    m = masks["S1"]
    assert m.shape == (480, 640)
    v, u = np.nonzero(m)
    assert u.min() >= CX - 20 and u.max() <= CX + 20 and v.min() >= CY - 20 and v.max() <= CY + 20
    assert m[int(CY), int(CX) + 15] and m[int(CY) + 15, int(CX)]      # along both members
    assert not m[int(CY) - 15, int(CX)] and not m[int(CY), int(CX) - 15]   # nothing beyond
    assert not m[int(CY) + 10, int(CX) + 10]                              # between them
    s2 = masks["S2"]                                   # node 4: member 2-4 only, upwards
    assert s2[int(CY) + 90, int(CX) + 100] and not s2[int(CY) + 100, int(CX) + 90]


def test_sensor_masks_refuse_an_unknown_node():
    xyz = np.array([[0.0, 0.0, 2.0], [0.2, 0.0, 2.0]])
    with pytest.raises(ValueError, match="node 5"):
        sensor_masks(P, xyz, [[1, 2]], D, [5], [[CX, CY]], ["S1"], (480, 640), half_size=5,
                     margin_px=1.0)
    with pytest.raises(ValueError, match="diameter"):
        member_masks(P, [[xyz[0], xyz[1]]], 0.0, FULL, margin_px=1.0)


def _joint_image(shift):
    """A joint of three tubes (dark on a bright ground) drawn ``shift`` px from where
    the projection puts them, anti-aliased on a 4× finer grid and blurred."""
    import cv2

    segs = [[[0.0, 0.0, 2.0], [0.1, 0.0, 2.0]], [[0.0, 0.0, 2.0], [0.0, -0.1, 2.0]],
            [[0.0, 0.0, 2.0], [-0.07, -0.07, 2.0]]]
    fine = 4
    # fine pixel k covers coarse [k/4 − 1/2, (k+1)/4 − 1/2): centre k/4 − 3/8
    Pf = np.array([[fine, 0, (fine - 1) / 2], [0, fine, (fine - 1) / 2], [0, 0, 1]]) @ P
    cover = silhouette_coverage(Pf, segs, D, (fine * 290, fine * 190, fine * 350, fine * 250),
                                shift=(fine * shift[0], fine * shift[1]))
    img = 200 - 150 * cover.reshape(60, fine, 60, fine).mean((1, 3))
    big = np.full((480, 640), 200.0)
    big[190:250, 290:350] = cv2.GaussianBlur(img, (0, 0), 0.7)
    return big, segs


def test_alignment_finds_the_shift_the_tubes_were_drawn_with():
    true = (0.6, -0.9)
    img, segs = _joint_image(true)
    shift, score = align_to_image(img, P, segs, D, (300, 200, 341, 241), reach_px=2.0)
    np.testing.assert_allclose(shift, true, atol=0.15)
    assert score > 0.9
    none, _ = align_to_image(img, P, segs, D, (300, 200, 341, 241), reach_px=0.0)
    np.testing.assert_array_equal(none, [0.0, 0.0])


def test_align_sensors_keeps_only_good_inner_shifts():
    img, segs = _joint_image((0.6, -0.9))
    xyz = np.array([s[0] for s in segs[:1]] + [s[1] for s in segs])
    conn = np.array([[1, 2], [1, 3], [1, 4]])
    got = align_sensors(img, P, xyz, conn, D, [[CX, CY]], ["S1"], half_size=20, reach_px=2.0)
    np.testing.assert_allclose(got["S1"][0], (0.6, -0.9), atol=0.15)
    # a flat image: no edge to align on, the projection stands
    flat = align_sensors(np.full((480, 640), 90.0), P, xyz, conn, D, [[CX, CY]], ["S1"],
                         half_size=20, reach_px=2.0)
    np.testing.assert_array_equal(flat["S1"][0], [0.0, 0.0])
    # beyond the reach: the best shift is at its edge, not kept
    far, _ = _joint_image((3.0, 0.0))
    beyond = align_sensors(far, P, xyz, conn, D, [[CX, CY]], ["S1"], half_size=20,
                           reach_px=1.0)
    np.testing.assert_array_equal(beyond["S1"][0], [0.0, 0.0])

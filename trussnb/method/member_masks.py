"""Member masks: the image pixels of the members at a sensor, from the calibration and the drawing.

A subset or a feature at a truss joint holds the tubes and the static background
beside them; only the tubes move with the joint. Their pixels follow from what a
user knows before measuring: the calibrated projection (stage 01's DLT ``Proj``,
and its lens, if any) and the structure (the nodes, the members between them and
the tubes' outer diameter D).

Each member's axis, from node A to node B, is projected to the ideal (pinhole)
image: a segment from a = π(A) to b = π(B). The tube's apparent half-width at
an axis point X is the image distance from the projected axis of π(X + r n),
with r = D/2 and n the unit vector normal to both the axis and the line of
sight through X: h ≈ f r / Z at depth Z (first order in r / Z; the exact
silhouette's half-angle asin(r/L) differs from atan(r/L) by r²/2L², 3e-6 at
5 m). Because 1/Z is affine in the image parameter along a projected line, so is
h: h(t) = (1 − t) h_a + t h_b, t ∈ [0, 1] along a → b. A pixel whose ideal
position q lies within h(t) − ``margin`` of the segment's nearest point is
inside the member's shrunk silhouette (the segment's ends are rounded with
their half-width: a joint's tubes, extended by r past the node as tubes are
when they meet, cover that disc).

A pixel is a sensor's when it is inside the shrunk silhouette of a member at the
sensor's node (the members "near" it) and no other member lies in front of that
member there, within its own silhouette grown by the margin (an occluding
member's edge is kept out as the background's is). The margin [px] covers
what makes the true edge uncertain: the pixel's own extent (a pixel centre
half a pixel diagonal, 0.71 px, inside the edge puts all of the pixel inside),
the lens's blur and the calibration's reprojection error.

With a lens, each image pixel is taken to the ideal image first
(:func:`trussnb.method.distortion.undistort_pixels`), so the masks are in the
image the video shows.

The drawing is not the structure as built, and the calibration has its error:
on the field world's full-profile tune seed the tubes lie 1–3 px (of a 1920-wide
image, the tube 8 px wide) from where the nominal nodes project. Each sensor's
silhouettes can therefore be moved onto the first frame's edges
(:func:`align_to_image`, :func:`align_sensors`) before the mask is drawn: the
shift that best correlates the predicted edges with the image's, kept only where
the correlation is clear (:data:`MIN_ALIGN_SCORE`).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

#: The least correlation of the predicted and the image's edges at which
#: :func:`align_sensors` moves a sensor's mask (below it the window's edges are not
#: the members', e.g. the far plane's tubes crossing behind; on the field world's
#: tune seed the joints that align well score 0.55–0.88, the ones that do not
#: 0.08–0.4).
MIN_ALIGN_SCORE = 0.5

__all__ = ["camera_centre", "projected_member", "member_distance", "member_masks",
           "silhouette_coverage", "align_to_image", "sensor_masks", "align_sensors",
           "MIN_ALIGN_SCORE"]


def camera_centre(projection: np.ndarray) -> np.ndarray:
    """The camera's centre C of a projection matrix: ``Proj`` (C, 1)ᵀ = 0.

    Parameters
    ----------
    projection : ndarray, shape (3, 4)
        ``Proj`` (Eq. 3).

    Returns
    -------
    ndarray, shape (3,)
        C [m]: −M⁻¹ p₄ with M the first three columns.
    """
    P = np.asarray(projection, float)
    return -np.linalg.solve(P[:, :3], P[:, 3])


def _project(P: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    h = X @ P[:, :3].T + P[:, 3]
    return h[..., :2] / h[..., 2:3], h[..., 2]


def projected_member(projection: np.ndarray, a_xyz, b_xyz, radius: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A tube's axis in the ideal image, its apparent half-width and depth at both ends.

    Parameters
    ----------
    projection : ndarray, shape (3, 4)
        ``Proj`` (Eq. 3), scaled so that w is the depth [m] (as
        :func:`trussnb.method.calibration.dlt` gives it).
    a_xyz, b_xyz : array_like, shape (3,)
        The member's end nodes [m].
    radius : float
        The tube's outer radius D / 2 [m].

    Returns
    -------
    ends : ndarray, shape (2, 2)
        The projected ends a, b [px] (u column, v row), ideal image.
    half_width : ndarray, shape (2,)
        The apparent half-width at a and b [px].
    depth : ndarray, shape (2,)
        The projective depth w at a and b [m] (negative: behind the camera).
    """
    P = np.asarray(projection, float)
    X = np.array([a_xyz, b_xyz], float)
    uv, w = _project(P, X)
    e = X[1] - X[0]
    e = e / np.linalg.norm(e)
    sight = X - camera_centre(P)                      # (2, 3) lines of sight
    n = np.cross(e, sight)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    side, _ = _project(P, X + radius * n)
    d = uv[1] - uv[0]
    L = np.hypot(*d)
    normal = np.array([-d[1], d[0]]) / L if L > 0 else np.array([0.0, 1.0])
    h = np.abs((side - uv) @ normal) if L > 0 else np.linalg.norm(side - uv, axis=1)
    return uv, h, w


def member_distance(q: np.ndarray, ends: np.ndarray, half_width: np.ndarray,
                    depth: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each image point's distance from a projected member's axis, the half-width and
    the member's depth there.

    Parameters
    ----------
    q : ndarray, shape (..., 2)
        Ideal image positions [px].
    ends, half_width, depth : ndarray
        :func:`projected_member`'s.

    Returns
    -------
    distance : ndarray, shape (...)
        Distance from the segment a–b (its nearest point, the ends included) [px].
    half_width : ndarray, shape (...)
        The apparent half-width at that nearest point [px] (linear in the segment's
        parameter).
    depth : ndarray, shape (...)
        The member's depth there [m] (1 / depth linear in the parameter).
    """
    a, b = ends
    d = b - a
    L2 = float(d @ d)
    t = np.zeros(q.shape[:-1]) if L2 == 0 else np.clip(((q - a) @ d) / L2, 0.0, 1.0)
    near = a + t[..., None] * d
    dist = np.linalg.norm(q - near, axis=-1)
    h = (1 - t) * half_width[0] + t * half_width[1]
    z = 1.0 / ((1 - t) / depth[0] + t / depth[1])
    return dist, h, z


def _ideal_grid(rect, lens, shift=(0.0, 0.0)) -> np.ndarray:
    """The ideal positions (rows, cols, 2) of the pixel centres of ``rect``, each moved
    by −``shift`` (the silhouettes drawn ``shift`` further on)."""
    from trussnb.method.distortion import undistort_pixels

    u0, v0, u1, v1 = rect
    vv, uu = np.mgrid[v0:v1, u0:u1].astype(float)
    q = np.stack([uu - shift[0], vv - shift[1]], -1)
    return q if lens is None else undistort_pixels(q, *lens)


class _Projected(list):
    """The members already projected (:func:`_projected`): (ends, half-widths, depths)."""


def _projected(projection, segments, diameter: float) -> _Projected:
    """:func:`projected_member` of every member (refused behind the camera)."""
    if isinstance(segments, _Projected):
        return segments
    out = _Projected()
    for s in np.asarray(segments, float).reshape(-1, 2, 3):
        ends, h, w = projected_member(projection, s[0], s[1], diameter / 2)
        if (w <= 0).any():
            raise ValueError(f"a member from {s[0]} to {s[1]} m reaches behind the camera")
        out.append((ends, h, w))
    return out


def _insets(projected: list, q: np.ndarray, reach: float):
    """(member, inset, depth) of each member whose silhouette comes within ``reach`` px of
    the points ``q``: inset = half-width − distance from the axis [px] (positive inside)."""
    lo, hi = q.reshape(-1, 2).min(0) - reach, q.reshape(-1, 2).max(0) + reach
    for k, (ends, h, w) in enumerate(projected):
        if (np.maximum(ends[0], ends[1]) + h.max() < lo).any() or \
                (np.minimum(ends[0], ends[1]) - h.max() > hi).any():
            continue                              # its silhouette's box misses the window
        dist, hw, z = member_distance(q, ends, h, w)
        yield k, hw - dist, z


def member_masks(projection: np.ndarray, segments: np.ndarray, diameter: float, rect, *,
                 margin_px: float, own: Sequence[bool] | None = None, lens=None,
                 shift=(0.0, 0.0)) -> np.ndarray:
    """The pixels of ``rect`` inside the shrunk silhouettes of some members, in front.

    Parameters
    ----------
    projection : ndarray, shape (3, 4)
        The calibrated ``Proj`` (Eq. 3; w the depth [m]).
    segments : ndarray, shape (member, 2, 3)
        Each member's end nodes [m].
    diameter : float
        The tubes' outer diameter D [m].
    rect : tuple of int
        The window (u0, v0, u1, v1) [px] of the image, u1 and v1 exclusive.
    margin_px : float
        The silhouettes are shrunk by it (an occluding member's grown by it) [px];
        a negative margin grows them instead (the edges' mixed pixels kept, and the
        background next to them).
    own : sequence of bool, length member, optional
        The members whose pixels are wanted (default all); the others only occlude.
    lens : tuple, optional
        (K, coeffs) of the lens (:func:`trussnb.stages.calibrate.lens_of`); None:
        the image is the ideal one.
    shift : (float, float), optional
        The silhouettes moved by (du, dv) [px] in the image (:func:`align_to_image`).

    Returns
    -------
    ndarray of bool, shape (v1 − v0, u1 − u0)
        True where the pixel's centre is inside an own member's silhouette shrunk
        by ``margin_px`` and no other member, grown by ``margin_px``, is nearer the
        camera there.

    Raises
    ------
    ValueError
        A non-positive diameter, or a member behind the camera.
    """
    if not diameter > 0:
        raise ValueError(f"the tubes' diameter must be positive, got {diameter}")
    projected = _projected(projection, segments, diameter)
    own = np.ones(len(projected), bool) if own is None else np.asarray(own, bool)
    q = _ideal_grid(rect, lens, shift)
    inside = np.zeros(q.shape[:2], bool)
    front = np.full(q.shape[:2], np.inf)       # nearest own member covering the pixel [m]
    block = np.full(q.shape[:2], np.inf)       # nearest other member covering it [m]
    for k, inset, z in _insets(projected, q, abs(margin_px) + 1.0):
        if own[k]:
            hit = inset > margin_px
            inside |= hit
            front = np.where(hit, np.minimum(front, z), front)
        else:
            hit = inset > -margin_px
            block = np.where(hit, np.minimum(block, z), block)
    return inside & (front < block)


def silhouette_coverage(projection: np.ndarray, segments: np.ndarray, diameter: float,
                        rect, *, lens=None, shift=(0.0, 0.0)) -> np.ndarray:
    """How much of each pixel of ``rect`` the members' silhouettes cover, 0–1.

    The share of a pixel 1 px wide across the nearest edge (the inset clipped to
    ±0.5 px), of any member: what the tubes alone would show.

    Parameters
    ----------
    projection, segments, diameter, rect, lens
        As :func:`member_masks`'s.
    shift : (float, float), optional
        The silhouettes moved by (du, dv) [px] in the image.

    Returns
    -------
    ndarray, shape (v1 − v0, u1 − u0)
        The coverage [1].
    """
    projected = _projected(projection, segments, diameter)
    q = _ideal_grid(rect, lens, shift)
    best = np.full(q.shape[:2], -np.inf)
    for _, inset, _ in _insets(projected, q, 1.0):
        best = np.maximum(best, inset)
    return np.clip(best + 0.5, 0.0, 1.0)


def align_to_image(image: np.ndarray, projection: np.ndarray, segments: np.ndarray,
                   diameter: float, rect, *, reach_px: float, lens=None, step: float = 0.25
                   ) -> tuple[np.ndarray, float]:
    """The image shift that puts the members' predicted edges on the image's.

    The calibration's error at a joint, and the as-built structure's departure
    from the drawing, move the tubes by a pixel or so from where the drawing
    projects them. Within ``reach_px`` each way, on a grid of ``step`` px, the
    gradient magnitude of the predicted :func:`silhouette_coverage` (blurred by a
    Gaussian of 0.7 px, a lens's) is correlated with the image's (normalised
    cross-correlation); the best grid shift is refined by a parabola each way.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        The reference frame (grey).
    projection, segments, diameter, rect, lens
        As :func:`member_masks`'s; ``rect`` the window compared.
    reach_px : float
        The largest shift tried each way [px]; 0 gives (0, 0).
    step : float, optional
        The fine grid's step [px].

    Returns
    -------
    shift : ndarray, shape (2,)
        (du, dv) [px] to draw the silhouettes with (``shift`` of :func:`member_masks`).
    score : float
        The correlation at the best grid shift [1] (0: no edge to align on).
    """
    import cv2

    if reach_px <= 0:
        return np.zeros(2), 0.0
    u0, v0, u1, v1 = rect
    img = np.asarray(image, float)[v0:v1, u0:u1]

    def grad(a):
        a = cv2.GaussianBlur(a, (0, 0), 0.7)
        return np.hypot(cv2.Sobel(a, cv2.CV_64F, 1, 0, ksize=3),
                        cv2.Sobel(a, cv2.CV_64F, 0, 1, ksize=3))[1:-1, 1:-1]

    g = grad(img)
    g = g - g.mean()
    segments = _projected(projection, segments, diameter)
    cache: dict = {}

    def score(du: float, dv: float) -> float:
        key = (round(du, 6), round(dv, 6))
        if key not in cache:
            c = grad(silhouette_coverage(projection, segments, diameter, rect, lens=lens,
                                         shift=(du, dv)))
            c = c - c.mean()
            den = np.sqrt(np.sum(c * c) * np.sum(g * g))
            cache[key] = float(np.sum(c * g) / den) if den > 0 else 0.0
        return cache[key]

    def best_on(us, vs):
        table = np.array([[score(du, dv) for du in us] for dv in vs])
        i, j = np.unravel_index(np.argmax(table), table.shape)
        return table, i, j

    # a 1 px grid over the reach, then the step's grid within a pixel of its best
    coarse = max(1.0, step)
    n = int(np.floor(reach_px / coarse))
    grid = np.arange(-n, n + 1) * coarse
    _, i, j = best_on(grid, grid)
    m = int(np.ceil(coarse / step))
    fine = np.arange(-m, m + 1) * step
    us = fine[np.abs(grid[j] + fine) <= reach_px + 1e-9] + grid[j]
    vs = fine[np.abs(grid[i] + fine) <= reach_px + 1e-9] + grid[i]
    table, i, j = best_on(us, vs)

    def vertex(a, b, c):
        den = a - 2 * b + c
        return min(max(0.5 * (a - c) / den, -0.5), 0.5) if den < 0 else 0.0

    di = vertex(table[i - 1, j], table[i, j], table[i + 1, j]) if 0 < i < len(vs) - 1 else 0.0
    dj = vertex(table[i, j - 1], table[i, j], table[i, j + 1]) if 0 < j < len(us) - 1 else 0.0
    return np.array([us[j] + dj * step, vs[i] + di * step]), float(max(table[i, j], 0.0))


def sensor_masks(projection: np.ndarray, xyz: np.ndarray, connectivity: np.ndarray,
                 diameter: float, sensor_nodes: Sequence[int], sensor_uv: np.ndarray,
                 labels: Sequence[str], image_shape: tuple[int, int], *, half_size: int,
                 margin_px: float, lens=None, shifts: dict | None = None
                 ) -> dict[str, np.ndarray]:
    """Each sensor's mask: the pixels of the members at its node, near the sensor.

    Parameters
    ----------
    projection : ndarray, shape (3, 4)
        The calibrated ``Proj`` (Eq. 3; w the depth [m]).
    xyz : ndarray, shape (node, 3)
        The structure's nodes [m]; row n − 1 is node n.
    connectivity : ndarray of int, shape (member, 2)
        Each member's end node numbers (1-based).
    diameter : float
        The tubes' outer diameter D [m].
    sensor_nodes : sequence of int
        Each sensor's node number.
    sensor_uv : ndarray, shape (sensor, 2)
        Each sensor in the image [px] (the window's centre).
    labels : sequence of str
        The sensors' names.
    image_shape : tuple of int
        The frame's (height, width) [px].
    half_size : int
        The window around each sensor the mask covers: ``2 half_size + 1`` px square
        [px] (clipped to the frame); False outside it.
    margin_px : float
        The silhouettes' shrink [px] (:func:`member_masks`).
    lens : tuple, optional
        (K, coeffs) of the lens; None: the image is the ideal one.
    shifts : dict, optional
        label → (du, dv) [px]: a sensor's silhouettes moved by it
        (:func:`align_sensors`); none: as projected.

    Returns
    -------
    dict of str to ndarray of bool, shape (height, width)
        label → the frame's mask (True: a pixel of a member at the sensor's node).

    Raises
    ------
    ValueError
        A sensor's node is not a node of the structure or no member meets there;
        as :func:`member_masks`.
    """
    H, W = image_shape
    xyz = np.asarray(xyz, float)
    conn = np.asarray(connectivity, int).reshape(-1, 2)
    segments = _projected(projection, xyz[conn - 1], diameter)
    out = {}
    for node, c, lab in zip(sensor_nodes, np.asarray(sensor_uv, float), labels):
        node = int(node)
        if not 1 <= node <= len(xyz):
            raise ValueError(f"sensor {lab}: node {node} is not a node of the structure "
                             f"(1..{len(xyz)})")
        own = (conn == node).any(1)
        if not own.any():
            raise ValueError(f"sensor {lab}: no member meets at node {node}")
        cu, cv = int(round(c[0])), int(round(c[1]))
        rect = (max(cu - half_size, 0), max(cv - half_size, 0),
                min(cu + half_size + 1, W), min(cv + half_size + 1, H))
        full = np.zeros((H, W), bool)
        if rect[2] > rect[0] and rect[3] > rect[1]:
            full[rect[1]:rect[3], rect[0]:rect[2]] = member_masks(
                projection, segments, diameter, rect, margin_px=margin_px, own=own,
                lens=lens, shift=(shifts or {}).get(str(lab), (0.0, 0.0)))
        out[str(lab)] = full
    return out


def align_sensors(image: np.ndarray, projection: np.ndarray, xyz: np.ndarray,
                  connectivity: np.ndarray, diameter: float, sensor_uv: np.ndarray,
                  labels: Sequence[str], *, half_size: int, reach_px: float,
                  min_score: float = MIN_ALIGN_SCORE, lens=None
                  ) -> dict[str, tuple[np.ndarray, float]]:
    """Each sensor's silhouettes put on the image's edges (:func:`align_to_image`).

    A shift is kept where the correlation reaches ``min_score`` and the best shift
    lies inside the reach (at its edge the true one may lie beyond); elsewhere the
    projection stands, (0, 0).

    Parameters
    ----------
    image : ndarray, shape (H, W)
        The reference frame (grey).
    projection, xyz, connectivity, diameter, sensor_uv, labels, half_size, lens
        As :func:`sensor_masks`'s; every member of the structure is drawn.
    reach_px : float
        The largest shift tried each way [px].
    min_score : float, optional
        The least correlation [1] a shift is kept at (default
        :data:`MIN_ALIGN_SCORE`).

    Returns
    -------
    dict of str to (ndarray, float)
        label → ((du, dv) [px], the correlation [1]).
    """
    H, W = np.shape(image)
    conn = np.asarray(connectivity, int).reshape(-1, 2)
    segments = _projected(projection, np.asarray(xyz, float)[conn - 1], diameter)
    step = min(0.25, reach_px / 2) if reach_px > 0 else 0.25
    out = {}
    for c, lab in zip(np.asarray(sensor_uv, float), labels):
        cu, cv = int(round(c[0])), int(round(c[1]))
        rect = (max(cu - half_size, 0), max(cv - half_size, 0),
                min(cu + half_size + 1, W), min(cv + half_size + 1, H))
        shift, score = align_to_image(image, projection, segments, diameter, rect,
                                      reach_px=reach_px, lens=lens, step=step)
        if score < min_score or np.abs(shift).max() >= reach_px - 1e-9:
            shift = np.zeros(2)
        out[str(lab)] = (shift, score)
    return out


"""Point picking on a video frame: the model behind the JupyterLab widget.

:class:`PickModel` holds what a user clicks on a frame, in four modes —
``control`` (points with known 3-D coordinates, for the DLT), ``measurement``
(points whose motion is measured), ``fixed`` (static scene points) and ``roi``
(rectangles) — and turns interface events into points:

* a click on empty image adds a point (labelled ``C1``, ``M1``, ``F1`` … by
  mode), snapped to sub-pixel when snapping is on;
* a press on a point (within ``pick_radius`` px) selects it; a drag moves
  it; the release snaps it again;
* ``delete`` removes the selected point; labels and 3-D coordinates are typed
  in (:meth:`PickModel.set_label`, :meth:`PickModel.set_xyz`);
* :meth:`PickModel.write` writes the CSVs that ``new-case`` reads
  (:mod:`trussnb.stages.user_case`), checking first that every control and
  measurement point has coordinates.

Snapping (:func:`snap_corner`, :func:`snap_centroid`) finds the corner
(OpenCV's ``cornerSubPix``) or the target centroid (the intensity-weighted
centroid of the blob under the click) near a click; ``snap=None`` keeps the
click as it is. The widget (:mod:`trussnb.widgets`) only draws this model
and forwards events to it, so everything here is tested without a browser.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from trussnb.io.case import USER_FILES, CaseError

__all__ = ["MODES", "SNAPS", "PickedPoint", "PickModel", "snap_corner", "snap_centroid"]

#: The picking modes and the file each writes (the names new-case reads).
MODES = {"control": USER_FILES["control_points"],
         "measurement": USER_FILES["measurement_points"],
         "fixed": USER_FILES["fixed_points"], "roi": USER_FILES["rois"]}
_PREFIX = {"control": "C", "measurement": "M", "fixed": "F", "roi": "R"}
#: Snapping choices.
SNAPS = ("corner", "centroid", None)


def _gray(frame: np.ndarray) -> np.ndarray:
    f = np.asarray(frame, float)
    return f.mean(axis=2) if f.ndim == 3 else f


def snap_corner(frame: np.ndarray, u: float, v: float, *, radius: int = 6) -> tuple[float, float]:
    """The sub-pixel corner nearest (u, v): OpenCV ``cornerSubPix`` in a
    (2 radius + 1)² window, started at the click. The click itself where the
    window leaves the frame or the refinement moves farther than ``radius``.

    Parameters
    ----------
    frame : ndarray, shape (h, w) or (h, w, 3)
        The frame (colour is averaged to grey).
    u, v : float
        The click [px].
    radius : int, optional
        The window's half size [px].

    Returns
    -------
    tuple of float
        The snapped (u, v) [px].
    """
    import cv2

    g = _gray(frame).astype(np.float32)
    h, w = g.shape
    if not (radius <= u < w - radius - 1 and radius <= v < h - radius - 1):
        return float(u), float(v)
    pt = np.array([[[u, v]]], np.float32)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 50, 1e-3)
    out = cv2.cornerSubPix(g, pt, (radius, radius), (-1, -1), crit)[0, 0]
    if np.hypot(out[0] - u, out[1] - v) > radius:
        return float(u), float(v)
    return float(out[0]), float(out[1])


def snap_centroid(frame: np.ndarray, u: float, v: float, *, radius: int = 8
                  ) -> tuple[float, float]:
    """The centroid of the target under (u, v): in a (2 radius + 1)² window the
    pixels on the click's side of the window's mid-level (halfway between its
    darkest and brightest), connected to the click, and a one-pixel ring around
    them (the target's anti-aliased edge), weighted by their contrast with the
    background. The click itself in a flat window.

    Parameters
    ----------
    frame : ndarray, shape (h, w) or (h, w, 3)
        The frame (colour is averaged to grey).
    u, v : float
        The click [px].
    radius : int, optional
        The window's half size [px].

    Returns
    -------
    tuple of float
        The centroid (u, v) [px].
    """
    from scipy import ndimage

    g = _gray(frame)
    h, w = g.shape
    u0, v0 = int(round(u)), int(round(v))
    r0, r1 = max(0, v0 - radius), min(h, v0 + radius + 1)
    c0, c1 = max(0, u0 - radius), min(w, u0 + radius + 1)
    win = g[r0:r1, c0:c1]
    lo, hi = float(win.min()), float(win.max())
    if hi - lo < 1e-6:
        return float(u), float(v)
    mid = 0.5 * (lo + hi)
    bright = g[min(max(v0, r0), r1 - 1), min(max(u0, c0), c1 - 1)] >= mid
    weight = (win - mid) if bright else (mid - win)
    mask = weight > 0
    lab, _ = ndimage.label(mask)
    k = lab[min(v0 - r0, win.shape[0] - 1), min(u0 - c0, win.shape[1] - 1)]
    if k == 0:
        return float(u), float(v)
    # the blob and a ring of one pixel (its anti-aliased edge), weighted by the contrast
    # with the background (the other side's extreme): unbiased on a flat background
    blob = ndimage.binary_dilation(lab == k, iterations=1)
    wts = np.where(blob, (win - lo) if bright else (hi - win), 0.0)
    rr, cc = np.mgrid[r0:r1, c0:c1]
    s = wts.sum()
    return float((wts * cc).sum() / s), float((wts * rr).sum() / s)


@dataclass
class PickedPoint:
    """One picked point (or ROI: ``size`` (width, height) [px] set)."""

    label: str
    u: float
    v: float
    xyz: tuple | None = None
    size: tuple | None = None


@dataclass
class PickModel:
    """What the user picks on one frame (see the module docstring).

    Parameters
    ----------
    frame : ndarray, shape (h, w) or (h, w, 3)
        The frame (the video's first).
    snap : {"corner", "centroid", None}, optional
        Sub-pixel snapping of clicks.
    pick_radius : float, optional
        A press this close to a point [px] selects it.
    snap_radius : int, optional
        The snapping window's half size [px].
    """

    frame: np.ndarray
    snap: str | None = "corner"
    pick_radius: float = 6.0
    snap_radius: int = 6
    mode: str = "control"
    points: dict = field(default_factory=lambda: {m: [] for m in MODES})
    selected: PickedPoint | None = None
    _dragged: bool = False
    _roi_start: tuple | None = None

    def __post_init__(self):
        if self.snap not in SNAPS:
            raise ValueError(f"snap must be one of {SNAPS}, got {self.snap!r}")

    # ----- events ------------------------------------------------------------
    def set_mode(self, mode: str) -> None:
        """Pick ``control``, ``measurement``, ``fixed`` points or ``roi`` rectangles.

        Parameters
        ----------
        mode : str
            A key of :data:`MODES`; the selection is cleared.
        """
        if mode not in MODES:
            raise ValueError(f"mode must be one of {list(MODES)}, got {mode!r}")
        self.mode, self.selected = mode, None

    def _snapped(self, u: float, v: float) -> tuple[float, float]:
        if self.snap == "corner":
            return snap_corner(self.frame, u, v, radius=self.snap_radius)
        if self.snap == "centroid":
            return snap_centroid(self.frame, u, v, radius=self.snap_radius)
        return float(u), float(v)

    def _nearest(self, u: float, v: float) -> PickedPoint | None:
        pts = self.points[self.mode]
        if not pts:
            return None
        d = [np.hypot(p.u - u, p.v - v) for p in pts]
        k = int(np.argmin(d))
        return pts[k] if d[k] <= self.pick_radius else None

    def press(self, u: float, v: float) -> PickedPoint | None:
        """A mouse press at image position (u, v): selects the point under it, or
        starts a new point (or an ROI's rectangle).

        Parameters
        ----------
        u, v : float
            The press [px].

        Returns
        -------
        PickedPoint or None
            The point of the current mode within ``pick_radius``, now selected, or None.
        """
        self._dragged = False
        hit = self._nearest(u, v)
        if hit is not None:
            self.selected = hit
            return hit
        self.selected = None
        if self.mode == "roi":
            self._roi_start = (float(u), float(v))
        return None

    def drag(self, u: float, v: float) -> None:
        """The mouse moved with the button down: the selected point follows.

        Parameters
        ----------
        u, v : float
            The mouse's position [px].
        """
        if self.selected is not None:
            self.selected.u, self.selected.v = float(u), float(v)
            self._dragged = True

    def release(self, u: float, v: float) -> PickedPoint | None:
        """The button released: a click on empty image adds a point (snapped); a
        dragged point is snapped where it was dropped; an ROI drag makes a rectangle.

        Parameters
        ----------
        u, v : float
            The release [px].

        Returns
        -------
        PickedPoint or None
            The selected, added or moved point (selected), or None for an ROI drag
            of less than 2 px in either direction.
        """
        if self.selected is not None:
            if self._dragged:
                self.selected.u, self.selected.v = self._snapped(u, v)
            return self.selected
        if self.mode == "roi" and self._roi_start is not None:
            (u0, v0), self._roi_start = self._roi_start, None
            if abs(u - u0) < 2 or abs(v - v0) < 2:
                return None
            p = PickedPoint(self._next_label(), 0.5 * (u0 + u), 0.5 * (v0 + v),
                            size=(abs(u - u0), abs(v - v0)))
            self.points["roi"].append(p)
            self.selected = p
            return p
        su, sv = self._snapped(u, v)
        p = PickedPoint(self._next_label(), su, sv)
        self.points[self.mode].append(p)
        self.selected = p
        return p

    def click(self, u: float, v: float) -> PickedPoint | None:
        """A click without drag (press and release at the same place).

        Parameters
        ----------
        u, v : float
            The click [px].

        Returns
        -------
        PickedPoint or None
            As :meth:`release`: the point selected or added.
        """
        self.press(u, v)
        return self.release(u, v)

    def _next_label(self) -> str:
        used = {p.label for ps in self.points.values() for p in ps}
        k = 1
        while f"{_PREFIX[self.mode]}{k}" in used:
            k += 1
        return f"{_PREFIX[self.mode]}{k}"

    # ----- edits -------------------------------------------------------------
    def _find(self, label: str) -> PickedPoint:
        for ps in self.points.values():
            for p in ps:
                if p.label == label:
                    return p
        raise KeyError(f"no point labelled {label!r}")

    def delete(self, label: str | None = None) -> None:
        """Delete the point ``label`` (default: the selected one).

        Parameters
        ----------
        label : str, optional
            The point's label; nothing happens if nothing is selected.
        """
        p = self._find(label) if label is not None else self.selected
        if p is None:
            return
        for ps in self.points.values():
            if p in ps:
                ps.remove(p)
        if self.selected is p:
            self.selected = None

    def set_label(self, old: str, new: str) -> None:
        """Rename a point; labels are unique over every mode (a CSV's key).

        Parameters
        ----------
        old : str
            Its label.
        new : str
            The new label (stripped): not empty, no comma, not another point's.
        """
        new = new.strip()
        if not new or "," in new:
            raise ValueError(f"label {new!r}: not empty, no comma")
        if new != old and any(p.label == new for ps in self.points.values() for p in ps):
            raise ValueError(f"label {new!r} is taken")
        self._find(old).label = new

    def set_xyz(self, label: str, x: float, y: float, z: float) -> None:
        """The point's 3-D coordinates [m] (control and measurement points).

        Parameters
        ----------
        label : str
            The point's label.
        x, y, z : float
            Its coordinates [m], finite.
        """
        xyz = tuple(float(c) for c in (x, y, z))
        if not np.isfinite(xyz).all():
            raise ValueError(f"{label}: coordinates must be finite, got {xyz}")
        self._find(label).xyz = xyz

    # ----- output -------------------------------------------------------------
    def write(self, folder) -> dict[str, Path]:
        """Write the CSVs of the modes that have points into ``folder``.

        Parameters
        ----------
        folder : path-like
            Created if needed; the files are named as :data:`MODES` says.

        Returns
        -------
        dict of str to Path
            Mode -> the file written, for the modes with points.

        Raises
        ------
        CaseError
            A control or measurement point without coordinates (all are named);
            nothing is written then.
        """
        missing = [p.label for m in ("control", "measurement") for p in self.points[m]
                   if p.xyz is None]
        if missing:
            raise CaseError(f"give the 3-D coordinates of {', '.join(missing)} before saving")
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        out = {}
        for mode, name in MODES.items():
            pts = self.points[mode]
            if not pts:
                continue
            if mode in ("control", "measurement"):
                rows = ["label,u,v,X,Y,Z"] + [f"{p.label},{p.u:.3f},{p.v:.3f},"
                                              + ",".join(f"{c:.6f}" for c in p.xyz) for p in pts]
            elif mode == "roi":
                rows = ["label,u,v,width,height"] + [f"{p.label},{p.u:.3f},{p.v:.3f},"
                                                     f"{p.size[0]:.3f},{p.size[1]:.3f}"
                                                     for p in pts]
            else:
                rows = ["label,u,v"] + [f"{p.label},{p.u:.3f},{p.v:.3f}" for p in pts]
            (folder / name).write_text("\n".join(rows) + "\n")
            out[mode] = folder / name
        return out

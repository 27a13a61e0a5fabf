"""Pinhole camera of the PBGM (SPEC §3; the paper's Eq. 2).

    w · (u, v, 1)ᵀ = K [R | T] (X, Y, Z, 1)ᵀ

u is the image column and v the row, pixel centres at integers (OpenCV's
convention); w is the projective depth (the point's depth along the optical
axis for this K). The synthetic camera is the *true* camera: the generator
and the evaluation code use it, the measurement pipeline never does.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from trussnb.model.structure import BAY_HEIGHT, BAY_LENGTH, CAPTURED_STATIONS, Truss

__all__ = ["Camera", "camera_from_params", "look_at", "check_view", "ViewError",
           "captured_region_points", "region_center"]


class ViewError(ValueError):
    """A camera pose does not see the whole captured region."""


@dataclass(frozen=True)
class Camera:
    """Intrinsics K (3×3), rotation R (world → camera) and translation T.

    The camera frame has x to the image right, y down the image and z along
    the optical axis.
    """

    K: np.ndarray
    R: np.ndarray
    T: np.ndarray
    width: int
    height: int

    @property
    def center(self) -> np.ndarray:
        """Optical centre in world coordinates [m]."""
        return -self.R.T @ self.T

    @property
    def projection_matrix(self) -> np.ndarray:
        """Proj = K [R | T], 3×4 (Eq. 2–3)."""
        return self.K @ np.c_[self.R, self.T]

    @property
    def focal(self) -> float:
        return float(self.K[0, 0])

    def to_camera(self, X: np.ndarray) -> np.ndarray:
        """World points (…, 3) to camera coordinates (…, 3).

        Parameters
        ----------
        X : array_like, shape (..., 3)
            World points [m].

        Returns
        -------
        ndarray, shape (..., 3)
            R X + T [m] (z along the optical axis).
        """
        return np.asarray(X) @ self.R.T + self.T

    def project(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (…, 2) as (u, v) and projective depth w (…).

        Parameters
        ----------
        X : array_like, shape (..., 3)
            World points [m].

        Returns
        -------
        uv : ndarray, shape (..., 2)
            Their pixel positions [px].
        w : ndarray, shape (...)
            Their depth along the optical axis [m] (≤ 0: behind the camera).
        """
        Xc = self.to_camera(X)
        w = Xc[..., 2]
        uvw = Xc @ self.K.T
        return uvw[..., :2] / w[..., None], w

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit ray directions (world) through pixel positions ``uv`` (…, 2).

        Parameters
        ----------
        uv : array_like, shape (..., 2)
            Pixel positions [px].

        Returns
        -------
        ndarray, shape (..., 3)
            Unit directions in world axes, from the camera's centre.
        """
        uv = np.asarray(uv, dtype=float)
        p = np.stack([uv[..., 0], uv[..., 1], np.ones(uv.shape[:-1])], -1)
        d = p @ np.linalg.inv(self.K).T @ self.R
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def scaled(self, factor: float) -> "Camera":
        """The same camera with the image resampled by ``factor``.

        Parameters
        ----------
        factor : float
            New image size over the old [1].

        Returns
        -------
        Camera
            K scaled about the pixel centres, the same pose, the size rounded.
        """
        S = np.diag([factor, factor, 1.0])
        # pixel centres at integers: u' + 0.5 = factor (u + 0.5)
        S[0, 2] = S[1, 2] = 0.5 * (factor - 1.0)
        return Camera(S @ self.K, self.R, self.T, round(self.width * factor),
                      round(self.height * factor))

    def to_json(self) -> str:
        """The camera as JSON text (what :meth:`from_json` reads).

        Returns
        -------
        str
            K, R, T as nested lists, width and height.
        """
        return json.dumps({"K": self.K.tolist(), "R": self.R.tolist(), "T": self.T.tolist(),
                           "width": self.width, "height": self.height})

    @classmethod
    def from_json(cls, text: str) -> "Camera":
        """A camera from :meth:`to_json`'s text.

        Parameters
        ----------
        text : str
            The JSON.

        Returns
        -------
        Camera
            The camera.
        """
        d = json.loads(text)
        return cls(np.array(d["K"]), np.array(d["R"]), np.array(d["T"]), int(d["width"]),
                   int(d["height"]))


def look_at(center: np.ndarray, target: np.ndarray, roll_deg: float = 0.0) -> tuple[
        np.ndarray, np.ndarray]:
    """Rotation and translation of a camera at ``center`` looking at ``target``.

    The image's x axis stays horizontal (before ``roll_deg``), y points down.

    Parameters
    ----------
    center, target : array_like, shape (3,)
        The camera's centre and the point it looks at [m] (not straight up or down).
    roll_deg : float, optional
        Rotation about the optical axis [°].

    Returns
    -------
    R : ndarray, shape (3, 3)
        World to camera rotation (rows: image x, image y, optical axis).
    T : ndarray, shape (3,)
        Translation, −R center [m].
    """
    center, target = np.asarray(center, float), np.asarray(target, float)
    f = target - center
    f /= np.linalg.norm(f)
    right = np.cross(f, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(f, right)
    a = np.deg2rad(roll_deg)
    r2 = np.cos(a) * right + np.sin(a) * down
    d2 = -np.sin(a) * right + np.cos(a) * down
    R = np.stack([r2, d2, f])
    return R, -R @ center


def region_center() -> np.ndarray:
    """Centre of the captured region (stations 3–10, near plane) [m], nominal.

    Returns
    -------
    ndarray, shape (3,)
        (x, 0, half the bay height) [m].
    """
    s0, s1 = CAPTURED_STATIONS[0], CAPTURED_STATIONS[-1]
    return np.array([(s0 + s1) / 2 * BAY_LENGTH, 0.0, BAY_HEIGHT / 2])


def camera_from_params(params) -> Camera:
    """The true camera of a case (SPEC §3): pose from yaw/pitch/distance.

    The camera sits on the near side (y < 0) at ``camera.distance_m`` from
    the look-at point (the captured region's centre plus ``aim_dx_m``,
    ``aim_dz_m``), at azimuth ``yaw_deg`` (positive: toward +x) and elevation
    ``pitch_deg`` (positive: above, looking down).

    Parameters
    ----------
    params : Params
        The case's parameters (``camera.*``, ``video.width``, ``video.height``).

    Returns
    -------
    Camera
        The camera; focal length ``focal_ratio`` × width [px], the principal point's
        offsets scaled from a 1920-wide image.
    """
    c = params.section("camera")
    W, H = params["video.width"], params["video.height"]
    target = region_center() + [c["aim_dx_m"], 0.0, c["aim_dz_m"]]
    yaw, pitch = np.deg2rad(c["yaw_deg"]), np.deg2rad(c["pitch_deg"])
    direction = np.array([np.sin(yaw) * np.cos(pitch), -np.cos(yaw) * np.cos(pitch),
                          np.sin(pitch)])
    R, T = look_at(target + c["distance_m"] * direction, target, c["roll_deg"])
    f = c["focal_ratio"] * W
    k = W / 1920.0
    K = np.array([[f, 0.0, (W - 1) / 2 + k * c["principal_dx_px"]],
                  [0.0, f, (H - 1) / 2 + k * c["principal_dy_px"]],
                  [0.0, 0.0, 1.0]])
    return Camera(K, R, T, W, H)


def captured_region_points(truss: Truss) -> np.ndarray:
    """Node coordinates of the captured region, both chords, both planes.

    Parameters
    ----------
    truss : Truss
        The truss.

    Returns
    -------
    ndarray, shape (4 n_stations, 3)
        The nodes' coordinates [m].
    """
    nodes = [truss.node(ch, p, s) for ch in ("bottom", "top") for p in ("near", "far")
             for s in CAPTURED_STATIONS]
    return truss.xyz[np.array(nodes) - 1]


def check_view(camera: Camera, truss: Truss, *, margin: float, case: str = "") -> None:
    """Raise :class:`ViewError` unless the captured region is in view with a margin.

    The captured region (stations 3–10, bottom and top chords, both planes,
    with the tube radius) must project inside the image shrunk by ``margin``
    (a fraction of width and height) and lie in front of the camera.

    Parameters
    ----------
    camera : Camera
        The camera.
    truss : Truss
        The truss.
    margin : float
        The border left free [1] (fraction of width and height).
    case : str, optional
        The case's name, for the message.
    """
    X = captured_region_points(truss)
    r = truss.section.outer_radius
    offsets = np.array([[dx, dy, dz] for dx in (-r, r) for dy in (-r, r) for dz in (-r, r)])
    X = (X[:, None, :] + offsets[None]).reshape(-1, 3)
    uv, w = camera.project(X)
    name = f"case {case!r}: " if case else ""
    if np.any(w <= 0.1):
        raise ViewError(f"{name}part of the captured region is behind the camera")
    lo = np.array([margin * camera.width, margin * camera.height])
    hi = np.array([(1 - margin) * camera.width - 1, (1 - margin) * camera.height - 1])
    out = (uv < lo) | (uv > hi)
    if out.any():
        raise ViewError(
            f"{name}the captured region spans u {uv[:, 0].min():.0f}..{uv[:, 0].max():.0f}, "
            f"v {uv[:, 1].min():.0f}..{uv[:, 1].max():.0f} px, outside the image "
            f"{camera.width}×{camera.height} less a {margin:.0%} margin; move the camera "
            f"back (distance_m) or widen the view (focal_ratio)")

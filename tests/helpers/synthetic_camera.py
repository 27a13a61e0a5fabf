"""A synthetic pinhole camera looking at the truss, shared by the conversion tests."""
import numpy as np

from trussnb.synth.camera import look_at


def camera_matrix(yaw=0.0, pitch=0.0, dist=4.0):
    """3×4 projection matrix of a 2000-px camera ``dist`` m from mid-span,
    turned by ``yaw`` and ``pitch`` [rad] (0, 0: a fronto-parallel view)."""
    target = np.array([2.56, 0.0, 0.2])
    d = np.array([np.sin(yaw) * np.cos(pitch), -np.cos(yaw) * np.cos(pitch), np.sin(pitch)])
    R, T = look_at(target + dist * d, target)
    K = np.array([[2000.0, 0, 959.5], [0, 2000.0, 539.5], [0, 0, 1]])
    return K @ np.c_[R, T]


def project(P, X):
    """Pixel positions (…, 2) of points X (…, 3) by Eq. 3."""
    h = X @ P[:, :3].T + P[:, 3]
    return h[..., :2] / h[..., 2:]


def calibration_points(truss):
    """Nodes and coordinates of a two-depth calibration set (both planes, 3 stations)."""
    nodes = np.array([truss.node(c, p, s) for c in ("bottom", "top") for p in ("near", "far")
                      for s in (3, 6, 10)])
    return nodes, truss.xyz[nodes - 1]

"""Natural frequencies and joint mode shapes of the field model (OpenSees eigen), the
vertical bending modes told apart (:func:`field_modes`)."""
from __future__ import annotations

import numpy as np
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.model.structure import Truss
from trussnb.synth._opensees import ops
from trussnb.synth.opensees_truth._model import DOFS, FieldModel

__all__ = ["field_modes"]


def _classify_vertical(shapes: np.ndarray, truss: Truss) -> np.ndarray:
    """Vertical bending modes: mostly z at the joints, near and far planes in phase."""
    u = shapes[:, :, :3]
    frac = (u[:, :, 2] ** 2).sum(1) / np.maximum((u**2).sum((1, 2)), 1e-300)
    near = [truss.node("bottom", "near", s) - 1 for s in range(15)]
    far = [truss.node("bottom", "far", s) - 1 for s in range(15)]
    zn, zf = u[:, near, 2], u[:, far, 2]
    sym, anti = ((zn + zf) ** 2).sum(1), ((zn - zf) ** 2).sum(1)
    return (frac >= 0.5) & (sym >= 0.5 * np.maximum(sym + anti, 1e-300))


def field_modes(model: FieldModel, n_modes: int) -> xr.Dataset:
    """Natural frequencies and joint mode shapes of the field model (OpenSees eigen).

    Parameters
    ----------
    model : FieldModel
        The model (built into the OpenSees domain here).
    n_modes : int
        Lowest modes computed (ARPACK, ``genBandArpack``).

    Returns
    -------
    xarray.Dataset
        ``frequency`` (mode) [Hz], ``shape`` (mode, node, dof) at the 56
        joints (OpenSees's mass normalisation; sign: largest translation
        positive), ``vertical_order`` (mode): 1, 2, 3 … for the vertical
        bending modes (mostly z, near and far planes in phase), 0 otherwise.
    """
    o = ops()
    model.build(o)
    lam = np.asarray(o.eigen(int(n_modes)), float)
    nj = model.n_joints
    shapes = np.array([[o.nodeEigenvector(n, m + 1) for n in range(1, nj + 1)]
                       for m in range(len(lam))])
    trans = shapes[:, :, :3].reshape(len(lam), -1)
    k = np.abs(trans).argmax(1)
    shapes *= np.sign(trans[np.arange(len(lam)), k])[:, None, None]
    o.wipe()
    vert = _classify_vertical(shapes, model.truss)
    return xr.Dataset(
        {"frequency": ("mode", np.sqrt(np.clip(lam, 0, None)) / (2 * np.pi),
                       cv.attrs("Hz", "natural frequency (OpenSees field model)")),
         "shape": (("mode", "node", "dof"), shapes,
                   cv.attrs("1", "mode shape at the joints (OpenSees normalisation)")),
         "vertical_order": ("mode", np.where(vert, np.cumsum(vert), 0).astype(np.int16),
                            cv.attrs("1", "order among vertical bending modes (0: other)"))},
        coords={"mode": ("mode", np.arange(1, len(lam) + 1), cv.attrs("1", "mode number")),
                "node": ("node", np.arange(1, nj + 1), cv.attrs("1", "node number")),
                "dof": ("dof", list(DOFS), cv.attrs("1", "degree of freedom"))})

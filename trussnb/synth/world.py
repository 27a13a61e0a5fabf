"""The synthetic world's structure of one case: the as-built truss with its
known damage (SPEC §1, Table 1), from which the truth is generated.

The measurement stages never build it: they know only the nominal drawing
(:mod:`trussnb.model`) and what they measured.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from trussnb.model.fe import FEModel, modal_analysis
from trussnb.model.structure import build_truss

__all__ = ["CaseModel", "as_built_scale", "case_model"]


@dataclass
class CaseModel:
    """The FE model of one case: geometry, damage and material."""

    model: FEModel
    e_factors: np.ndarray
    E: float
    G: float
    density: float

    def modes(self, n_modes: int = 20) -> xr.Dataset:
        """Modal analysis of this case (see :func:`trussnb.model.fe.modal_analysis`)."""
        return modal_analysis(self.model, n_modes=n_modes, E=self.E, G=self.G,
                              density=self.density, e_factors=self.e_factors)


def as_built_scale(params) -> tuple[float, float, float]:
    """The PBGM's (longitudinal, lateral, vertical) as-built / nominal factors."""
    return (params["structure.as_built_longitudinal"], params["structure.as_built_lateral"],
            params["structure.as_built_vertical"])


def case_model(params, *, as_built: bool = True) -> CaseModel:
    """FE model of a case from its parameters.

    as_built : bool
        True for the PBGM's structure (the as-built factors of
        ``params``), False for the nominal drawing a user knows.
    """
    scale = as_built_scale(params) if as_built else (1.0, 1.0, 1.0)
    model = FEModel.from_truss(build_truss(scale))
    f = model.damage_factors(params["damage.member"], params["damage.reduction"])
    return CaseModel(model, f, params["material.youngs_modulus"],
                     params["material.shear_modulus"], params["material.density"])

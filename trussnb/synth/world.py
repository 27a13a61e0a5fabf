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

__all__ = ["CaseModel", "as_built_scale", "case_model", "truth_modes"]


@dataclass
class CaseModel:
    """The FE model of one case: geometry, damage and material."""

    model: FEModel
    e_factors: np.ndarray
    E: float
    G: float
    density: float

    def modes(self, n_modes: int = 20) -> xr.Dataset:
        """Modal analysis of this case (see :func:`trussnb.model.fe.modal_analysis`).

        Parameters
        ----------
        n_modes : int, optional
            Modes computed.

        Returns
        -------
        xarray.Dataset
            The modes of the case's model with its material and damage.
        """
        return modal_analysis(self.model, n_modes=n_modes, E=self.E, G=self.G,
                              density=self.density, e_factors=self.e_factors)


def as_built_scale(params) -> tuple[float, float, float]:
    """The PBGM's (longitudinal, lateral, vertical) as-built / nominal factors.

    Parameters
    ----------
    params : Params
        The case's parameters (``structure.as_built_*``).

    Returns
    -------
    tuple of float
        The three factors [1].
    """
    return (params["structure.as_built_longitudinal"], params["structure.as_built_lateral"],
            params["structure.as_built_vertical"])


def case_model(params, *, as_built: bool = True) -> CaseModel:
    """FE model of a case from its parameters.

    Parameters
    ----------
    params : Params
        The case's parameters (structure, damage, material).
    as_built : bool
        True for the PBGM's structure (the as-built factors of
        ``params``), False for the nominal drawing a user knows.

    Returns
    -------
    CaseModel
        The FE model, the members' Young's modulus factors of the case's damage
        and the material.
    """
    scale = as_built_scale(params) if as_built else (1.0, 1.0, 1.0)
    model = FEModel.from_truss(build_truss(scale))
    f = model.damage_factors(params["damage.member"], params["damage.reduction"])
    return CaseModel(model, f, params["material.youngs_modulus"],
                     params["material.shear_modulus"], params["material.density"])


def truth_modes(params, built: CaseModel | None = None, n_modes: int = 20) -> xr.Dataset:
    """The natural modes of the model the case's truth is generated from (evaluation only).

    The "exact" column of Table 4 and Figs. 8 and 11: in the paper world the
    truth is the modal superposition of trussnb's own as-built FE model
    (:meth:`CaseModel.modes`), in the field world the OpenSeesPy model of
    :func:`trussnb.synth.opensees_truth.build_field_model` with the same
    as-built geometry, material, damage and imperfection seed as
    :func:`trussnb.synth.field.field_truth`'s record. Stage 00 stores it
    beside the truth (``truth_modes``).

    Parameters
    ----------
    params : Params
        The case's parameters (``truth.engine`` chooses the model).
    built : CaseModel, optional
        :func:`case_model` of ``params`` (as built), if already made.
    n_modes : int, optional
        Lowest modes computed.

    Returns
    -------
    xarray.Dataset
        ``frequency`` (mode) [Hz], ``shape`` (mode, node, dof) at the 56
        joints, ``vertical_order`` (mode): 1, 2, 3 … for the vertical bending
        modes, 0 for the others; attribute ``model`` names the model.
    """
    built = case_model(params, as_built=True) if built is None else built
    if params["truth.engine"] == "opensees":
        from trussnb.synth.opensees_truth import (FieldModelOptions, build_field_model,
                                                  field_modes)

        model = build_field_model(
            built.model.truss, e_factors=built.e_factors,
            options=FieldModelOptions(youngs_modulus=built.E, shear_modulus=built.G,
                                      density=built.density))
        modes, name = field_modes(model, n_modes=n_modes), "OpenSeesPy field model (the truth's)"
    else:
        modes, name = built.modes(n_modes), "trussnb FE model, as built (the truth's)"
    out = modes[["frequency", "shape", "vertical_order"]]
    out.attrs = {"model": name, "case": params.case}
    return out

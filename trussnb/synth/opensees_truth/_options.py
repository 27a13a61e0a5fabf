"""Settings of the as-built model (:class:`FieldModelOptions`) and their physical
defaults: the bearings' stiffness (a laminated elastomeric pad, a steel rocker) and the
Rayleigh damping's coefficients."""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS

__all__ = ["MEMBER_KINDS", "elastomeric_pad_stiffness", "FieldModelOptions",
           "rayleigh_coefficients"]

#: The member kinds of :class:`trussnb.model.structure.Member`.
MEMBER_KINDS = ("bottom_chord", "top_chord", "vertical", "end_post", "diagonal",
                "bottom_transverse", "top_transverse", "bottom_bracing", "top_bracing")


def elastomeric_pad_stiffness(a: float, b: float, layer_t: float, n_layers: int = 1,
                              shear_modulus: float = 0.9e6, bulk_modulus: float = 2.0e9
                              ) -> tuple[float, float]:
    """Compression and shear stiffness of a rectangular (laminated) elastomeric bearing.

    Compression: k_v = E_c A / (n t) with the compression modulus of a bonded
    layer of shape factor S = a b / (2 t (a + b)), E_c = 6 G S² (Gent &
    Lindley 1959), corrected for the elastomer's bulk compressibility,
    1 / E_c' = 1 / E_c + 1 / K (AASHTO LRFD Bridge Design Specifications
    §14.7.5; EN 1337-3 uses the same S); shear: k_h = G A / (n t).

    Parameters
    ----------
    a, b : float
        Plan dimensions of the pad [m].
    layer_t : float
        Thickness t of one elastomer layer [m] (between steel shims).
    n_layers : int, optional
        Number n of elastomer layers.
    shear_modulus : float, optional
        G of the elastomer [Pa]; 0.9 MPa is EN 1337-3's nominal value.
    bulk_modulus : float, optional
        K of the elastomer [Pa]; 2000 MPa (AASHTO, EN 1337-3).

    Returns
    -------
    k_vertical : float
        Compression stiffness [N/m].
    k_shear : float
        Shear stiffness [N/m].
    """
    area = a * b
    S = area / (2.0 * layer_t * (a + b))
    Ec = 1.0 / (1.0 / (6.0 * shear_modulus * S**2) + 1.0 / bulk_modulus)
    h = n_layers * layer_t
    return Ec * area / h, shear_modulus * area / h


# A laminated pad of 60 × 60 mm with two 3 mm elastomer layers under each bottom-chord end
# of this 5.5 m laboratory truss: S = 5, k_v ≈ 76 MN/m, k_h ≈ 0.54 MN/m.
_PAD_KV, _PAD_KH = elastomeric_pad_stiffness(0.06, 0.06, 0.003, 2)
# The expansion end is a steel rocker: rolling leaves only the gravity restoring stiffness
# k = W / R of a rocker of radius R under its reaction W (≈ 150 N, a quarter of the ≈ 60 kg
# truss, on R ≈ 10 mm). A pad's shear stiffness in x (0.54 MN/m) would exceed the whole
# bottom chord's axial stiffness E A / L ≈ 0.33 MN/m and turn the truss into a tied arch.
_ROCKER_K = 150.0 / 0.010


@dataclass(frozen=True)
class FieldModelOptions:
    """Settings of the as-built OpenSees model, each with its physical reason.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    n_sub : int
        Elements per member (≥ 4 for the member modes; 4 resolves a member's
        first bending mode to < 1 % and keeps the model at 536 nodes).
    rigid_end_m : float
        Length of the rigid end zone at each member end [m]: the part of the
        member inside the gusset plate / joint block, taken as about one tube
        diameter (15.5 mm); framed structures are commonly modelled with
        rigid end offsets of the joint's size.
    eccentricity_m : float
        Connection eccentricity [m]: each member end's axis misses the joint's
        work point by this distance, in a seeded direction perpendicular to
        the member. 3.9 mm = 0.25 D: EN 1993-1-8 §5.1.5(5) lets a designer
        ignore eccentricities up to 0.25 d₀ in hollow-section joints, so
        fabricated joints carry them unmodelled.
    bow_ratio : float
        Amplitude of the members' initial sine bow as a fraction of the
        length [1]: L/1000 is the geometric member bow of the ECCS (1976)
        buckling curves and within EN 1090-2's straightness tolerance (L/750).
    connection_stiffness_ratio : float
        Rotational stiffness S_j of each member-to-joint connection, in units
        of the member's E I / L [1]; ``inf`` (default) makes the connections
        rigid (no springs): with finite values the diagonals' local modes fall
        into the 40–50 Hz band and the third vertical mode more than 10 %
        below the nominal one (measured: S_j = 4 E I / L gives 44 Hz). EN
        1993-1-8 §5.2.2.5 calls a connection semi-rigid between 0.5 E I / L
        and 8 E I / L. The spring (``zeroLength``, the same S_j about all
        three axes) sits between the joint and the member's rigid end zone;
        its translations are tied by springs 10³ times the member's E A / L.
        Semi-rigid connections of the cross members and bracing alone (single
        bolts) move the lateral–torsional modes onto the third vertical one
        (MAC 0.83 at S_j = 8 E I / L).
    connection_kinds : tuple of str
        The member kinds (:data:`MEMBER_KINDS`) whose connections get the
        springs when ``connection_stiffness_ratio`` is finite (default all).
    joint_mass_ratio : float
        Connection mass lumped at a joint, as a share of half the mass of the
        members framing into it [1]: weight estimates of steel trusses add
        5–10 % for gussets and bolts.
    bearing_vertical : float
        Vertical stiffness of each bearing [N/m]: the compression stiffness
        of a laminated 60 × 60 mm pad with two 3 mm elastomer layers
        (:func:`elastomeric_pad_stiffness`), ≈ 76 MN/m.
    bearing_longitudinal : float
        Longitudinal (x) stiffness of the fixed bearings at s = 0 [N/m]: the
        steel pin and its bracket, taken as stiff as the pad in compression.
        (An elastomer-only restraint in x, ≲ 1 MN/m, lets the whole truss
        sway longitudinally and changes the second vertical mode beyond
        recognition: MAC 0.6 against the nominal one.)
    bearing_lateral : float
        Lateral (y) stiffness of all four bearings [N/m]: the pad's shear
        stiffness G A / t ≈ 0.54 MN/m (the pin's axis runs across, so y is
        held by the elastomer only).
    bearing_free : float
        Longitudinal stiffness of the expansion bearings at s = 14 [N/m]: a
        steel rocker, whose only restoring stiffness under microvibration is
        gravity's, k = W / R (reaction W ≈ 150 N, radius R ≈ 10 mm): soft, but
        not the ideal roller's zero.
    bearing_loss_factor : float
        Loss factor η of the bearings [1]: each bearing spring gets a
        parallel dashpot c = η k / ω₁ (ω₁ the first damping anchor), the
        equivalent viscous damping of a hysteretic elastomer at that
        frequency (natural rubber η ≈ 0.05–0.15). Concentrated at the
        supports, this damping is not proportional (complex modes). Default
        0: the measured damping is all in the Rayleigh term.
    damping_ratios : tuple of float
        Damping ratios [1] at the two anchor frequencies: 2 % at the first
        vertical mode, 1 % at 50 Hz — within the 1–2 % measured on bolted
        steel footbridges and trusses (Bachmann et al. 1995, 'Vibration
        problems in structures'; SPEC §2), highest for the fundamental mode,
        whose large amplitudes work the bolted joints' friction most.
    damping_anchor_hz : tuple of float
        The two anchor frequencies [Hz] of the Rayleigh damping (Chopra,
        'Dynamics of structures', §11.4): the first vertical mode (≈ 8 Hz)
        and 50 Hz; between them ζ dips to ≈ 0.9 % (near 33 Hz), above 50 Hz
        it grows with frequency.
    youngs_modulus, shear_modulus, density : float
        E, G [Pa] and ρ [kg/m³]: the paper's effective values (G > E is the
        paper's, kept as is).
    imperfection_seed : int
        Seed of the bows and eccentricities: a property of the structure, so
        the same for every case of a world.
    system : str
        OpenSees linear system of equations (SparseGeneral measured fastest
        of BandGeneral, BandSPD, ProfileSPD, SparseGeneral and UmfPack for
        this model with a factor-once Newmark).
    """

    n_sub: int = 4
    rigid_end_m: float = 0.015
    eccentricity_m: float = 0.25 * 0.01554
    bow_ratio: float = 1.0e-3
    connection_stiffness_ratio: float = float("inf")
    connection_kinds: tuple[str, ...] = MEMBER_KINDS
    joint_mass_ratio: float = 0.075
    bearing_vertical: float = _PAD_KV
    bearing_longitudinal: float = _PAD_KV
    bearing_lateral: float = _PAD_KH
    bearing_free: float = _ROCKER_K
    bearing_loss_factor: float = 0.0
    damping_ratios: tuple[float, float] = (0.02, 0.01)
    damping_anchor_hz: tuple[float, float] = (8.0, 50.0)
    youngs_modulus: float = YOUNGS_MODULUS
    shear_modulus: float = SHEAR_MODULUS
    density: float = DENSITY
    imperfection_seed: int = 2024
    system: str = "SparseGeneral"

    def __post_init__(self):
        if int(self.n_sub) < 1:
            raise ValueError(f"n_sub must be ≥ 1, got {self.n_sub}")
        if not self.connection_stiffness_ratio > 0:
            raise ValueError(f"connection_stiffness_ratio must be > 0 (inf: rigid), got "
                             f"{self.connection_stiffness_ratio}")
        for name in ("rigid_end_m", "eccentricity_m", "bow_ratio", "joint_mass_ratio",
                     "bearing_loss_factor"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be ≥ 0, got {getattr(self, name)}")
        for name in ("bearing_vertical", "bearing_longitudinal", "bearing_lateral",
                     "bearing_free", "youngs_modulus", "shear_modulus", "density"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        f1, f2 = self.damping_anchor_hz
        if not 0 < f1 < f2:
            raise ValueError(f"damping_anchor_hz must be increasing and positive, got "
                             f"{self.damping_anchor_hz}")
        alpha, beta = rayleigh_coefficients(*self.damping_ratios, f1, f2)
        if min(self.damping_ratios) <= 0 or alpha < 0 or beta < 0:
            raise ValueError(f"damping_ratios {self.damping_ratios} at {self.damping_anchor_hz} "
                             f"Hz give a negative Rayleigh factor (α = {alpha:.3g}, "
                             f"β = {beta:.3g})")

    def as_dict(self) -> dict:
        """The options as a plain dict (for attributes and JSON).

        Returns
        -------
        options : dict
            Field name → value (tuples as lists, ``inf`` as the string "inf").
        """
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
            elif isinstance(v, float) and not np.isfinite(v):
                d[k] = str(v)
        return d


def rayleigh_coefficients(zeta1: float, zeta2: float, f1_hz: float, f2_hz: float
                          ) -> tuple[float, float]:
    """α, β of C = α M + β K with damping ratios ζ₁ at f₁ and ζ₂ at f₂.

    ζ(ω) = α / (2 ω) + β ω / 2 (Chopra, 'Dynamics of structures', Eq. 11.4.9),
    solved at the two anchors.

    Parameters
    ----------
    zeta1, zeta2 : float
        Damping ratios at the anchors [1].
    f1_hz, f2_hz : float
        Anchor frequencies [Hz].

    Returns
    -------
    alpha : float
        Mass factor [1/s].
    beta : float
        Stiffness factor [s].
    """
    w1, w2 = 2 * np.pi * f1_hz, 2 * np.pi * f2_hz
    d = w2**2 - w1**2
    return 2 * w1 * w2 * (zeta1 * w2 - zeta2 * w1) / d, 2 * (zeta2 * w2 - zeta1 * w1) / d

"""Finite-element model of the truss: 3-D Euler–Bernoulli frames (SPEC §1).

Each member is one two-node frame element with 6 DOF a node (ux, uy, uz,
rx, ry, rz) and a consistent mass matrix (Przemieniecki 1968). The global
matrices are kept split by material constant,

    K = E · K_E + G · K_G,      M = ρ · M₀,

where K_E holds the axial and bending terms per unit E, K_G the torsion per
unit G and M₀ the mass per unit density. Twin tuning (the paper's Eq. 13)
relies on that split: at (a·E, a·G, b·ρ) every eigenvalue is (a/b) times the
one at (E, G, ρ).

Damage (the paper's Table 1) is a reduction of E in one member: its K_E
contribution is multiplied by (1 − reduction).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, Truss

__all__ = ["FEModel", "frame_element_matrices", "modal_analysis",
           "classify_vertical_modes", "DOFS"]

DOFS = ("ux", "uy", "uz", "rx", "ry", "rz")


def _local_frames(xi: np.ndarray, xj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrices (n, 3, 3) global → local and lengths (n,).

    Local x runs from node i to node j; for a circular section any pair of
    perpendicular axes will do: z is taken as the global z projected off the
    axis (global x for members parallel to z).
    """
    d = xj - xi
    length = np.linalg.norm(d, axis=1)
    e1 = d / length[:, None]
    ref = np.tile([0.0, 0.0, 1.0], (len(d), 1))
    parallel = np.abs(e1[:, 2]) > 0.99
    ref[parallel] = [1.0, 0.0, 0.0]
    e2 = np.cross(ref, e1)
    e2 /= np.linalg.norm(e2, axis=1)[:, None]
    e3 = np.cross(e1, e2)
    return np.stack([e1, e2, e3], axis=1), length


def frame_element_matrices(length: np.ndarray, area: float, inertia: float,
                           torsion: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local 12×12 matrices per unit E, per unit G and per unit ρ.

    Parameters
    ----------
    length : array_like, shape (n,)
        Element lengths [m].
    area : float
        A [m²].
    inertia : float
        I = Iy = Iz [m⁴].
    torsion : float
        J [m⁴] (polar moment Ip = J for a tube).

    Returns
    -------
    ke : ndarray, shape (n, 12, 12)
        Axial and bending stiffness per unit E: [m] translation–translation,
        [m²] translation–rotation, [m³] rotation–rotation entries.
    kg : ndarray, shape (n, 12, 12)
        Torsional stiffness per unit G [m³].
    m0 : ndarray, shape (n, 12, 12)
        Consistent mass per unit ρ: [m³] translation–translation, [m⁴]
        translation–rotation, [m⁵] rotation–rotation entries.

    Notes
    -----
    Local DOF order (u, v, w, θx, θy, θz) at node i then node j.
    """
    L = np.asarray(length, dtype=float)
    n = len(L)
    ke = np.zeros((n, 12, 12))
    kg = np.zeros((n, 12, 12))
    m0 = np.zeros((n, 12, 12))

    def put(mat, i, j, val):
        mat[:, i, j] += val
        if i != j:
            mat[:, j, i] += val

    # axial
    a = area / L
    put(ke, 0, 0, a); put(ke, 6, 6, a); put(ke, 0, 6, -a)
    # torsion (per unit G)
    t = torsion / L
    put(kg, 3, 3, t); put(kg, 9, 9, t); put(kg, 3, 9, -t)
    # bending in the x–y plane (v, θz): DOFs 1, 5, 7, 11
    # bending in the x–z plane (w, θy): DOFs 2, 4, 8, 10 (θy = −dw/dx)
    EI = inertia
    for (v1, r1, v2, r2), sgn in (((1, 5, 7, 11), 1.0), ((2, 4, 8, 10), -1.0)):
        put(ke, v1, v1, 12 * EI / L**3); put(ke, v2, v2, 12 * EI / L**3)
        put(ke, v1, v2, -12 * EI / L**3)
        put(ke, r1, r1, 4 * EI / L); put(ke, r2, r2, 4 * EI / L)
        put(ke, r1, r2, 2 * EI / L)
        put(ke, v1, r1, sgn * 6 * EI / L**2); put(ke, v1, r2, sgn * 6 * EI / L**2)
        put(ke, v2, r1, -sgn * 6 * EI / L**2); put(ke, v2, r2, -sgn * 6 * EI / L**2)
        mL = area * L / 420
        put(m0, v1, v1, 156 * mL); put(m0, v2, v2, 156 * mL); put(m0, v1, v2, 54 * mL)
        put(m0, r1, r1, 4 * L**2 * mL); put(m0, r2, r2, 4 * L**2 * mL)
        put(m0, r1, r2, -3 * L**2 * mL)
        put(m0, v1, r1, sgn * 22 * L * mL); put(m0, v1, r2, -sgn * 13 * L * mL)
        put(m0, v2, r1, sgn * 13 * L * mL); put(m0, v2, r2, -sgn * 22 * L * mL)
    # axial and torsional mass
    ma = area * L / 6
    put(m0, 0, 0, 2 * ma); put(m0, 6, 6, 2 * ma); put(m0, 0, 6, ma)
    mt = torsion * L / 6
    put(m0, 3, 3, 2 * mt); put(m0, 9, 9, 2 * mt); put(m0, 3, 9, mt)
    return ke, kg, m0


@dataclass
class FEModel:
    """Assembled frame model of a truss geometry.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    truss : Truss or None
        The truss, or None for a plain node set (e.g. a test beam).
    ke_el, kg_el, m0_el : ndarray, shape (n_members, 12, 12)
        Element matrices in global axes, per unit E, G and ρ (units as
        :func:`frame_element_matrices`).
    dof_index : ndarray of int, shape (n_members, 12)
        Global DOF numbers of each element.
    fixed : ndarray of bool, shape (n_dof,)
        Constrained DOFs (supports).
    rotations : ndarray, shape (n_members, 3, 3)
        Rotation matrices global → local of each element [1].
    lengths : ndarray, shape (n_members,)
        Element lengths [m].
    n_nodes : int
        Number of nodes (n_dof = 6 n_nodes).
    section : Section
        The members' cross-section.
    """

    truss: Truss | None
    ke_el: np.ndarray
    kg_el: np.ndarray
    m0_el: np.ndarray
    dof_index: np.ndarray
    fixed: np.ndarray
    rotations: np.ndarray
    lengths: np.ndarray
    n_nodes: int
    section: object

    @classmethod
    def from_geometry(cls, xyz: np.ndarray, connectivity: np.ndarray, section,
                      fixed: np.ndarray, truss: Truss | None = None) -> "FEModel":
        """Frame model of any node set (numbers 1..n) and member list.

        Parameters
        ----------
        xyz : ndarray, shape (n_nodes, 3)
            Node coordinates [m]; row ``n - 1`` is node ``n``.
        connectivity : array_like of int, shape (n_el, 2)
            Node numbers of each element's ends.
        section : Section
            :class:`~trussnb.model.structure.Section` of every element.
        fixed : array_like of bool, shape (6 n_nodes,)
            Constrained DOFs.
        truss : Truss, optional
            The truss the geometry belongs to.

        Returns
        -------
        model : FEModel
            The assembled element matrices and supports.
        """
        conn = np.asarray(connectivity) - 1
        xi, xj = xyz[conn[:, 0]], xyz[conn[:, 1]]
        R, L = _local_frames(xi, xj)
        ke, kg, m0 = frame_element_matrices(L, section.area, section.second_moment,
                                            section.torsion_constant)
        T = np.zeros((len(L), 12, 12))
        for b in range(4):
            T[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = R
        Tt = np.transpose(T, (0, 2, 1))
        glob = lambda k: Tt @ k @ T  # noqa: E731
        dof = np.concatenate([6 * conn[:, :1] + np.arange(6), 6 * conn[:, 1:] + np.arange(6)],
                             axis=1)
        return cls(truss, glob(ke), glob(kg), glob(m0), dof, np.asarray(fixed, bool), R, L,
                   len(xyz), section)

    @classmethod
    def from_truss(cls, truss: Truss, *, supported: bool = True) -> "FEModel":
        """Build element matrices and supports for ``truss``.

        Supports (SPEC §1): bottom nodes at s = 0, both planes, ux uy uz
        fixed; bottom nodes at s = 14: uy uz fixed, ux free; rotations free.

        Parameters
        ----------
        truss : Truss
            The truss geometry.
        supported : bool, optional
            Apply the supports (False: every DOF free).

        Returns
        -------
        model : FEModel
            The frame model of ``truss``.
        """
        fixed = np.zeros(6 * truss.n_nodes, dtype=bool)
        if supported:
            for plane in ("near", "far"):
                n0 = truss.node("bottom", plane, 0) - 1
                fixed[6 * n0:6 * n0 + 3] = True
                n14 = truss.node("bottom", plane, 14) - 1
                fixed[6 * n14 + 1:6 * n14 + 3] = True
        return cls.from_geometry(truss.xyz, truss.connectivity, truss.section, fixed, truss)

    @property
    def n_dof(self) -> int:
        """Number of DOFs, 6 per node.

        Returns
        -------
        n_dof : int
            6 n_nodes.
        """
        return 6 * self.n_nodes

    def _assemble(self, el: np.ndarray, factors: np.ndarray | None = None) -> np.ndarray:
        n = self.n_dof
        out = np.zeros((n, n))
        if factors is not None:
            el = el * np.asarray(factors)[:, None, None]
        ii = np.broadcast_to(self.dof_index[:, :, None], el.shape)
        jj = np.broadcast_to(self.dof_index[:, None, :], el.shape)
        np.add.at(out, (ii.ravel(), jj.ravel()), el.ravel())
        return out

    def matrices(self, *, e_factors: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Global (K_E, K_G, M₀), full size (all 336 DOF, supports not removed).

        Parameters
        ----------
        e_factors : ndarray, shape (n_members,), optional
            Per-member factor on E (damage) [1]; 1 everywhere by default.

        Returns
        -------
        K_E : ndarray, shape (n_dof, n_dof)
            Stiffness per unit E (units as :func:`frame_element_matrices`).
        K_G : ndarray, shape (n_dof, n_dof)
            Stiffness per unit G.
        M0 : ndarray, shape (n_dof, n_dof)
            Mass per unit ρ.
        """
        return (self._assemble(self.ke_el, e_factors), self._assemble(self.kg_el),
                self._assemble(self.m0_el))

    def damage_factors(self, member_index: int | None, reduction: float) -> np.ndarray:
        """Per-member E factors for a reduction of E in captured member ``member_index``.

        Parameters
        ----------
        member_index : int or None
            Captured-region member index (1..29); 0 or None: no damage.
        reduction : float
            Relative reduction of E in that member [1], in [0, 1).

        Returns
        -------
        factors : ndarray, shape (n_members,)
            1 − ``reduction`` for the member, 1 elsewhere [1].

        Raises
        ------
        ValueError
            ``reduction`` outside [0, 1), or ``member_index`` not in the captured
            region.
        """
        f = np.ones(len(self.lengths))
        if member_index:
            if not 0.0 <= reduction < 1.0:
                raise ValueError(f"stiffness reduction must be in [0, 1), got {reduction}")
            f[self.truss.member_by_index(member_index)] = 1.0 - reduction
        return f

    def total_mass(self, density: float = DENSITY) -> float:
        """Σ ρ A L over the members [kg].

        Parameters
        ----------
        density : float, optional
            Density ρ [kg/m³].

        Returns
        -------
        mass : float
            Total mass of the members [kg].
        """
        return density * self.section.area * float(self.lengths.sum())


def classify_vertical_modes(shapes: np.ndarray, truss: Truss, *,
                            min_vertical_fraction: float = 0.5,
                            min_symmetric_fraction: float = 0.5) -> np.ndarray:
    """Flag vertical bending modes.

    A mode is vertical bending when most of its translational amplitude is in
    z (Σuz² / Σ|u|² at least ``min_vertical_fraction``) and the near and far
    trusses move up and down together: of the bottom chords' vertical motion,
    the part common to both planes, ‖zn + zf‖², holds at least
    ``min_symmetric_fraction`` of ‖zn + zf‖² + ‖zn − zf‖². Torsion (planes in
    opposition) fails the second test; a damaged near-plane member that mixes
    the second vertical mode with its lateral–torsional neighbour keeps the
    dominant character in each.

    Parameters
    ----------
    shapes : ndarray, shape (n_modes, n_nodes, 6)
        Mode shapes, DOFs (ux, uy, uz, rx, ry, rz), any scaling.
    truss : Truss
        The truss the nodes belong to.
    min_vertical_fraction : float, optional
        Least share of the translational amplitude in z [1].
    min_symmetric_fraction : float, optional
        Least share of the bottom chords' vertical motion common to both
        planes [1].

    Returns
    -------
    is_vertical : ndarray of bool, shape (n_modes,)
        True for the vertical bending modes.
    """
    u = shapes[:, :, :3]
    frac = (u[:, :, 2] ** 2).sum(1) / np.maximum((u**2).sum((1, 2)), 1e-300)
    near = [truss.node("bottom", "near", s) - 1 for s in range(15)]
    far = [truss.node("bottom", "far", s) - 1 for s in range(15)]
    zn, zf = u[:, near, 2], u[:, far, 2]
    sym = ((zn + zf) ** 2).sum(1)
    anti = ((zn - zf) ** 2).sum(1)
    return (frac >= min_vertical_fraction) & (sym >= min_symmetric_fraction * np.maximum(
        sym + anti, 1e-300))


def modal_analysis(model: FEModel, *, n_modes: int = 20, E: float = YOUNGS_MODULUS,
                   G: float = SHEAR_MODULUS, density: float = DENSITY,
                   e_factors: np.ndarray | None = None,
                   matrices: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                   ) -> xr.Dataset:
    """Natural frequencies and mass-normalised mode shapes.

    Solves (E·K_E + G·K_G) φ = ω² ρ·M₀ φ on the free DOFs.

    Parameters
    ----------
    model : FEModel
        The frame model.
    n_modes : int, optional
        Number of lowest modes returned.
    E, G, density : float, optional
        Young's modulus [Pa], shear modulus [Pa], density [kg/m³].
    e_factors : ndarray, shape (n_members,), optional
        Per-member E factors (damage) [1].
    matrices : tuple of ndarray, optional
        Pre-assembled (K_E, K_G, M₀), each (n_dof, n_dof) (skips assembly
        when called repeatedly).

    Returns
    -------
    xarray.Dataset
        ``frequency`` (mode) [Hz], ``shape`` (mode, node, dof) mass-normalised
        (φᵀMφ = 1, supports included as zeros) [m or rad per sqrt(kg)],
        ``is_vertical`` (mode) and ``vertical_order`` (mode): 1, 2, 3 … for the
        vertical bending modes in order of frequency, 0 for the others. Sign:
        the largest translational component of each mode is positive.
    """
    KE, KG, M0 = matrices if matrices is not None else model.matrices(e_factors=e_factors)
    free = ~model.fixed
    K = (E * KE + G * KG)[np.ix_(free, free)]
    M = (density * M0)[np.ix_(free, free)]
    n = min(n_modes, K.shape[0])
    lam, vec = scipy.linalg.eigh(K, M, subset_by_index=[0, n - 1], driver="gvx",
                                 check_finite=False)
    full = np.zeros((n, model.n_dof))
    full[:, free] = vec.T
    shapes = full.reshape(n, model.n_nodes, 6)
    trans = shapes[:, :, :3].reshape(n, -1)
    k = np.abs(trans).argmax(1)
    sign = np.sign(trans[np.arange(n), k])
    shapes *= sign[:, None, None]
    freq = np.sqrt(np.clip(lam, 0, None)) / (2 * np.pi)
    vert = (classify_vertical_modes(shapes, model.truss) if model.truss is not None
            else np.zeros(n, bool))
    order = np.where(vert, np.cumsum(vert), 0)
    return xr.Dataset(
        {
            "frequency": ("mode", freq, cv.attrs("Hz", "natural frequency")),
            "shape": (("mode", "node", "dof"), shapes,
                      cv.attrs("1", "mass-normalised mode shape (m or rad per sqrt(kg))")),
            "is_vertical": ("mode", vert.astype(np.int8),
                            cv.attrs("1", "vertical bending mode (1) or not (0)")),
            "vertical_order": ("mode", order.astype(np.int16),
                               cv.attrs("1", "order among vertical bending modes (0: other)")),
        },
        coords={
            "mode": ("mode", np.arange(1, n + 1), cv.attrs("1", "mode number")),
            "node": ("node", np.arange(1, model.n_nodes + 1), cv.attrs("1", "node number")),
            "dof": ("dof", list(DOFS), cv.attrs("1", "degree of freedom")),
        },
    )

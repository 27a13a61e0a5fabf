"""Digital-twin tuning by a restricted exhaustive search (the paper's §4, Eq. 13).

The twin is the *nominal* FE model (what a user knows). Its Young's modulus,
shear modulus and density are scaled by factors (a, c, b) on a grid over
[0.95, 1.2] with step 1e-3 — 251³ ≈ 15.8 million points — and the objective
(Eq. 13, equal weights L1 = L2 = 1)

    J(a, b, c) = Σ_k ((ω_k − ω_exp,k) / ω_exp,k)² + Σ_k (1 − MAC(φ_k, φ_exp,k))

is evaluated at every point for the first three vertical modes, with φ the
vertical shape at the 16 captured sensor nodes.

Exactly and fast, by the structure of the problem: with K = E·K_E + G·K_G
and M = ρ·M₀, the eigenvalues at (a E, c G, b ρ) are (a/b) times those at
(E, (c/a) G, ρ), and the mode shapes depend only on r = c/a. A sweep over r
(modes followed by MAC along it, so a lateral–torsional mode crossing a
vertical one is not mistaken for it), a cubic spline in r, and the
closed-form factor a/b cover the whole grid.

Identifiability: J depends on (a, b) only through a/b, so every grid point
with the optimal a/b and c/a ties; the search reports that set.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from trussnb.model.fe import FEModel, modal_analysis
from trussnb.method.modal_id import mac

__all__ = ["GRID", "vertical_modes_at", "RatioSweep", "sweep_shear_ratio", "objective",
           "exhaustive_search", "SearchResult", "brute_force_objective"]

#: The paper's grid of factors: 0.95 … 1.2 with step 1e-3 (251 values).
GRID = np.round(np.arange(950, 1201) * 1e-3, 3)


def vertical_modes_at(model: FEModel, sensors: np.ndarray, *, E: float, G: float,
                      density: float, e_factors=None, matrices=None, n_vertical: int = 3,
                      n_modes: int = 24, previous: np.ndarray | None = None):
    """Frequencies and sensor vertical shapes of the model's first vertical modes.

    With ``previous`` shapes, each is matched to the vertical mode of highest
    MAC among all computed modes (following modes along a sweep); otherwise
    the FE's own vertical classification is used.

    Parameters
    ----------
    model : FEModel
        The frame model.
    sensors : ndarray of int, shape (n_sensors,)
        Node numbers of the sensors (16 for the truss).
    E : float
        Young's modulus [Pa].
    G : float
        Shear modulus [Pa].
    density : float
        Density [kg/m³].
    e_factors : ndarray, shape (n_members,), optional
        Per-member E factors [1] (damage).
    matrices : tuple of ndarray, optional
        Pre-assembled (K_E, K_G, M₀) of :meth:`FEModel.matrices`.
    n_vertical : int, optional
        Number of vertical modes without ``previous``.
    n_modes : int, optional
        Number of lowest modes computed.
    previous : ndarray, shape (n_prev, n_sensors), optional
        Shapes [1] to follow, one per mode returned; the returned shapes take
        their signs.

    Returns
    -------
    freqs : ndarray, shape (n_vertical,)
        Natural frequencies [Hz] (n_prev of them with ``previous``).
    shapes : ndarray, shape (n_vertical, n_sensors)
        Vertical (uz) shapes at the sensors [1], unit norm.
    """
    m = modal_analysis(model, n_modes=n_modes, E=E, G=G, density=density,
                       e_factors=e_factors, matrices=matrices)
    shapes = m.shape.sel(node=sensors, dof="uz").values
    freqs = m.frequency.values
    if previous is None:
        idx = np.flatnonzero(m.vertical_order.values > 0)[:n_vertical]
    else:
        idx = [int(np.argmax([mac(s, p) for s in shapes])) for p in previous]
    sh = shapes[idx]
    sh = sh / np.linalg.norm(sh, axis=1, keepdims=True)
    if previous is not None:
        sh *= np.sign(np.sum(sh * previous, axis=1))[:, None]
    return freqs[idx], sh


@dataclass
class RatioSweep:
    """Frequencies and shapes of the vertical modes along r = (G factor)/(E factor).

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    r : ndarray, shape (n_r,)
        Ratios r [1], increasing.
    freq : ndarray, shape (n_r, n_modes)
        Frequencies [Hz] at E, r·G, ρ.
    shapes : ndarray, shape (n_r, n_modes, n_sensors)
        Sensor vertical shapes [1], unit norm.
    """

    r: np.ndarray
    freq: np.ndarray      # (n_r, n_modes) at E, r·G, ρ
    shapes: np.ndarray    # (n_r, n_modes, n_sensors)

    def __post_init__(self):
        self._f = CubicSpline(self.r, self.freq, axis=0)
        self._s = CubicSpline(self.r, self.shapes, axis=0)

    def frequencies(self, r):
        """Cubic-spline frequencies at ratios r (…,) → (…, n_modes) [Hz].

        Parameters
        ----------
        r : float or ndarray, shape (…)
            Ratios (G factor)/(E factor) [1].

        Returns
        -------
        freq : ndarray, shape (…, n_modes)
            Frequencies at E, r·G, ρ [Hz].
        """
        return self._f(r)

    def mode_shapes(self, r):
        """Cubic-spline sensor vertical shapes at ratios r, renormalised.

        Parameters
        ----------
        r : float or ndarray, shape (…)
            Ratios (G factor)/(E factor) [1].

        Returns
        -------
        shapes : ndarray, shape (…, n_modes, n_sensors)
            Shapes [1], unit norm.
        """
        s = self._s(r)
        return s / np.linalg.norm(s, axis=-1, keepdims=True)


def sweep_shear_ratio(model: FEModel, sensors: np.ndarray, *, E: float, G: float,
                      density: float, e_factors=None,
                      r_range=(GRID[0] / GRID[-1], GRID[-1] / GRID[0]), n_r: int = 41,
                      start_shapes: np.ndarray | None = None, n_modes: int = 24
                      ) -> RatioSweep:
    """Eigen-solve the model along r ∈ ``r_range`` (Chebyshev points, both ends).

    The modes are followed by MAC from the point nearest r = 1 outwards:
    there, the first three vertical modes of the FE classification (the SPEC
    truss) or, with ``start_shapes``, the modes most like those shapes (any
    structure, e.g. a user's ``structure.yaml``, whose found modes were
    paired with its FE modes).

    Parameters
    ----------
    model : FEModel
        The frame model.
    sensors : ndarray of int, shape (n_sensors,)
        Node numbers of the sensors.
    E : float
        Young's modulus [Pa] (the nominal drawing's; the SPEC truss's is
        :data:`trussnb.model.structure.YOUNGS_MODULUS`).
    G : float
        Shear modulus at r = 1 [Pa].
    density : float
        Density [kg/m³].
    e_factors : ndarray, shape (n_members,), optional
        Per-member E factors [1] (damage).
    r_range : tuple of float, optional
        (lowest, highest) r [1]; default the extremes of c/a on :data:`GRID`.
    n_r : int, optional
        Number of ratios.
    start_shapes : ndarray, shape (k, n_sensors), optional
        Sensor shapes [1] of the k modes to follow (default: the FE
        classification's three vertical modes).
    n_modes : int, optional
        Lowest modes computed at each r, among which they are followed.

    Returns
    -------
    sweep : RatioSweep
        Frequencies [Hz] and shapes [1] of the followed modes at each r.
    """
    k = np.arange(n_r)
    r = 0.5 * (r_range[0] + r_range[1]) - 0.5 * (r_range[1] - r_range[0]) * np.cos(
        np.pi * k / (n_r - 1))
    mats = model.matrices(e_factors=e_factors)
    order = np.argsort(np.abs(r - 1.0))      # start at r = 1 (FE classification), walk out
    k_modes = 3 if start_shapes is None else len(start_shapes)
    freq = np.zeros((n_r, k_modes))
    shp = np.zeros((n_r, k_modes, len(sensors)))
    f0, s0 = vertical_modes_at(model, sensors, E=E, G=G * r[order[0]], density=density,
                               matrices=mats, previous=start_shapes, n_modes=n_modes)
    freq[order[0]], shp[order[0]] = f0, s0
    done = {int(order[0])}
    for side in (1, -1):
        prev = s0
        start = int(order[0])
        j = start + side
        while 0 <= j < n_r:
            f, s = vertical_modes_at(model, sensors, E=E, G=G * r[j], density=density,
                                     matrices=mats, previous=prev, n_modes=n_modes)
            freq[j], shp[j] = f, s
            prev = s
            done.add(j)
            j += side
    return RatioSweep(r, freq, shp)


def objective(freq: np.ndarray, shapes: np.ndarray, f_exp: np.ndarray, phi_exp: np.ndarray
              ) -> np.ndarray:
    """Eq. 13 with equal weights; freq (…, k), shapes (…, k, n) → J (…).

    Parameters
    ----------
    freq : ndarray, shape (…, k)
        Model frequencies [Hz].
    shapes : ndarray, shape (…, k, n)
        Model shapes at the n sensors [1].
    f_exp : ndarray, shape (k,)
        Identified frequencies [Hz].
    phi_exp : ndarray, shape (k, n)
        Identified shapes [1].

    Returns
    -------
    J : ndarray, shape (…)
        Σ_k ((ω_k − ω_exp,k) / ω_exp,k)² + Σ_k (1 − MAC(φ_k, φ_exp,k)) [1].
    """
    df = ((freq - f_exp) / f_exp) ** 2
    num = np.einsum("...kn,kn->...k", shapes, phi_exp) ** 2
    den = np.einsum("...kn,...kn->...k", shapes, shapes) * np.sum(phi_exp**2, axis=1)
    return df.sum(-1) + (1.0 - num / den).sum(-1)


@dataclass
class SearchResult:
    """The exhaustive search's optimum and its tie set.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    J : float
        Eq. 13 at the optimum [1].
    ratio_E_rho : float
        Ratio a / b at the optimum [1].
    ratio_G_E : float
        Ratio c / a at the optimum [1].
    ties : ndarray, shape (n, 3)
        Grid factors (E, rho, G) [1] with the optimal J.
    frequencies : ndarray, shape (k,)
        Tuned twin's frequencies [Hz].
    shapes : ndarray, shape (k, n_sensors)
        Tuned twin's sensor vertical shapes [1], unit norm.
    J_grid_min_per_c : ndarray, shape (n_grid,)
        Min over (a, b) of J for each G factor [1].
    """

    J: float
    ratio_E_rho: float          # a / b at the optimum
    ratio_G_E: float            # c / a at the optimum
    ties: np.ndarray            # (n, 3) grid factors (E, rho, G) with the optimal J
    frequencies: np.ndarray     # tuned twin's frequencies [Hz]
    shapes: np.ndarray
    J_grid_min_per_c: np.ndarray  # min over (a, b) of J for each G factor


def exhaustive_search(sweep: RatioSweep, f_exp: np.ndarray, phi_exp: np.ndarray, *,
                      grid: np.ndarray = GRID, tie_rtol: float = 1e-9) -> SearchResult:
    """Eq. 13 at every point of grid³ (E factor a, ρ factor b, G factor c).

    J(a, b, c) = F(sqrt(a/b) · f(c/a), φ(c/a)): the spline gives f and φ on
    the 251² (a, c) pairs, then all b at once.

    Parameters
    ----------
    sweep : RatioSweep
        The model's modes along r (:func:`sweep_shear_ratio`).
    f_exp : ndarray, shape (k,)
        Identified frequencies [Hz], k the sweep's modes.
    phi_exp : ndarray, shape (k, n_sensors)
        Identified sensor vertical shapes [1].
    grid : ndarray, shape (n_grid,), optional
        Factor values [1] for a, b and c; default :data:`GRID`.
    tie_rtol : float, optional
        Relative tolerance on J of a tie [1].

    Returns
    -------
    result : SearchResult
        Optimum, tie set and tuned twin.
    """
    A, C = np.meshgrid(grid, grid, indexing="ij")          # (a, c)
    R = C / A
    f_r = sweep.frequencies(R)                             # (a, c, k)
    s_r = sweep.mode_shapes(R)                             # (a, c, k, n)
    mac_term = objective(np.broadcast_to(f_exp, f_r.shape), s_r, f_exp, phi_exp)  # shapes only
    best = np.inf
    J_min_c = np.full(len(grid), np.inf)
    store = np.empty((len(grid), len(grid), len(grid)))
    for ib, b in enumerate(grid):
        f = np.sqrt(A / b)[..., None] * f_r
        J = (((f - f_exp) / f_exp) ** 2).sum(-1) + mac_term
        store[:, ib, :] = J
        J_min_c = np.minimum(J_min_c, J.min(axis=0))
        best = min(best, float(J.min()))
    # |best|: with exact data 1 − MAC rounds to −1e-16, and J's minimum can be below 0
    ties = np.argwhere(store <= best + tie_rtol * abs(best) + 1e-300)
    a, b, c = grid[ties[:, 0]], grid[ties[:, 1]], grid[ties[:, 2]]
    k = 0
    r = c[k] / a[k]
    freq = np.sqrt(a[k] / b[k]) * sweep.frequencies(r)
    return SearchResult(best, float(a[k] / b[k]), float(r), np.c_[a, b, c], freq,
                        sweep.mode_shapes(r), J_min_c)


def brute_force_objective(model: FEModel, sensors, f_exp, phi_exp, a: float, b: float,
                          c: float, *, E: float, G: float, density: float, matrices=None,
                          reference_shapes=None):
    """Eq. 13 and the frequencies from a direct eigen solve at one grid point.

    Parameters
    ----------
    model : FEModel
        The frame model.
    sensors : ndarray of int, shape (n_sensors,)
        Node numbers of the sensors.
    f_exp : ndarray, shape (k,)
        Identified frequencies [Hz].
    phi_exp : ndarray, shape (k, n_sensors)
        Identified sensor vertical shapes [1].
    a, b, c : float
        Factors on E, ρ and G [1].
    E, G, density : float
        The nominal Young's and shear moduli [Pa] and density [kg/m³] the
        factors multiply.
    matrices : tuple of ndarray, optional
        Pre-assembled (K_E, K_G, M₀) of :meth:`FEModel.matrices`.
    reference_shapes : ndarray, shape (k, n_sensors), optional
        Shapes [1] to match the modes to (:func:`vertical_modes_at`'s
        ``previous``); default the FE classification.

    Returns
    -------
    J : float
        Eq. 13 [1].
    freqs : ndarray, shape (k,)
        The model's frequencies [Hz].
    """
    f, s = vertical_modes_at(model, sensors, E=a * E, G=c * G,
                             density=b * density, matrices=matrices,
                             previous=reference_shapes)
    return float(objective(f, s, f_exp, phi_exp)), f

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
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS

__all__ = ["GRID", "vertical_modes_at", "RatioSweep", "sweep_shear_ratio", "objective",
           "exhaustive_search", "SearchResult", "brute_force_objective"]

#: The paper's grid of factors: 0.95 … 1.2 with step 1e-3 (251 values).
GRID = np.round(np.arange(950, 1201) * 1e-3, 3)


def vertical_modes_at(model: FEModel, sensors: np.ndarray, *, E: float, G: float,
                      density: float, e_factors=None, matrices=None, n_vertical: int = 3,
                      n_modes: int = 24, previous: np.ndarray | None = None):
    """Frequencies (n_vertical,) [Hz] and sensor vertical shapes (n_vertical, 16).

    With ``previous`` shapes, each is matched to the vertical mode of highest
    MAC among all computed modes (following modes along a sweep); otherwise
    the FE's own vertical classification is used.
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
    """Frequencies and shapes of the vertical modes along r = (G factor)/(E factor)."""

    r: np.ndarray
    freq: np.ndarray      # (n_r, n_modes) at E, r·G, ρ
    shapes: np.ndarray    # (n_r, n_modes, n_sensors)

    def __post_init__(self):
        self._f = CubicSpline(self.r, self.freq, axis=0)
        self._s = CubicSpline(self.r, self.shapes, axis=0)

    def frequencies(self, r):
        """Cubic-spline frequencies at ratios r (…,) → (…, n_modes) [Hz]."""
        return self._f(r)

    def mode_shapes(self, r):
        s = self._s(r)
        return s / np.linalg.norm(s, axis=-1, keepdims=True)


def sweep_shear_ratio(model: FEModel, sensors: np.ndarray, *, E: float = YOUNGS_MODULUS,
                      G: float = SHEAR_MODULUS, density: float = DENSITY, e_factors=None,
                      r_range=(GRID[0] / GRID[-1], GRID[-1] / GRID[0]), n_r: int = 41
                      ) -> RatioSweep:
    """Eigen-solve the model along r ∈ ``r_range`` (Chebyshev points, both ends)."""
    k = np.arange(n_r)
    r = 0.5 * (r_range[0] + r_range[1]) - 0.5 * (r_range[1] - r_range[0]) * np.cos(
        np.pi * k / (n_r - 1))
    mats = model.matrices(e_factors=e_factors)
    order = np.argsort(np.abs(r - 1.0))      # start at r = 1 (FE classification), walk out
    freq = np.zeros((n_r, 3))
    shp = np.zeros((n_r, 3, len(sensors)))
    f0, s0 = vertical_modes_at(model, sensors, E=E, G=G * r[order[0]], density=density,
                               matrices=mats)
    freq[order[0]], shp[order[0]] = f0, s0
    done = {int(order[0])}
    for side in (1, -1):
        prev = s0
        start = int(order[0])
        j = start + side
        while 0 <= j < n_r:
            f, s = vertical_modes_at(model, sensors, E=E, G=G * r[j], density=density,
                                     matrices=mats, previous=prev)
            freq[j], shp[j] = f, s
            prev = s
            done.add(j)
            j += side
    return RatioSweep(r, freq, shp)


def objective(freq: np.ndarray, shapes: np.ndarray, f_exp: np.ndarray, phi_exp: np.ndarray
              ) -> np.ndarray:
    """Eq. 13 with equal weights; freq (…, k), shapes (…, k, n) → J (…)."""
    df = ((freq - f_exp) / f_exp) ** 2
    num = np.einsum("...kn,kn->...k", shapes, phi_exp) ** 2
    den = np.einsum("...kn,...kn->...k", shapes, shapes) * np.sum(phi_exp**2, axis=1)
    return df.sum(-1) + (1.0 - num / den).sum(-1)


@dataclass
class SearchResult:
    """The exhaustive search's optimum and its tie set."""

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
    ties = np.argwhere(store <= best * (1 + tie_rtol) + 1e-300)
    a, b, c = grid[ties[:, 0]], grid[ties[:, 1]], grid[ties[:, 2]]
    k = 0
    r = c[k] / a[k]
    freq = np.sqrt(a[k] / b[k]) * sweep.frequencies(r)
    return SearchResult(best, float(a[k] / b[k]), float(r), np.c_[a, b, c], freq,
                        sweep.mode_shapes(r), J_min_c)


def brute_force_objective(model: FEModel, sensors, f_exp, phi_exp, a: float, b: float,
                          c: float, *, matrices=None, reference_shapes=None):
    """Eq. 13 and the frequencies from a direct eigen solve at one grid point."""
    f, s = vertical_modes_at(model, sensors, E=a * YOUNGS_MODULUS, G=c * SHEAR_MODULUS,
                             density=b * DENSITY, matrices=matrices,
                             previous=reference_shapes)
    return float(objective(f, s, f_exp, phi_exp)), f

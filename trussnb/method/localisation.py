"""Where is the damage: the member and the stiffness loss that explain a damaged case's
modes.

The paper builds each damaged twin from the *known* damage (Fig. 11); a user wants the
inverse. With the twin tuned on the undamaged case (its E, G, ρ), every member m of the
structure and every reduction r of its E on a grid (0 … 0.95, step 0.01) predicts the
relative change of each tracked mode's frequency, δ_k(m, r) = f_k(m, r) / f_k(0) − 1, and
the change of its vertical shape at the sensors, Δφ_k(m, r) = φ_k(m, r) − φ_k(0). The
measured changes — the damaged case's modes against the undamaged case's, so that the
twin's own constant error cancels to first order — are compared through

    J(m, r) = Σ_k (δ_k(m, r) − δ̂_k)² / σ²_δ,k + Σ_k Σ_p (Δφ_kp(m, r) − Δφ̂_kp)² / σ²_φ,kp,

the σ² the sums of the two cases' variances (their bootstrap standard errors,
:mod:`trussnb.method.uncertainty`). J is a χ² of the measurement errors, so the
reductions with J(m*, r) − J_min ≤ χ²₁(level) form the interval on the best member's
reduction (profile likelihood), and a member whose best J is within χ²₁(level) of the
overall best cannot be told from it by these data.

**Fast, exact where it matters.** A stiffness loss in one member changes K by
r E K_m, K_m of rank ≤ 6. The screen solves each member's eigenproblem in a
Rayleigh–Ritz basis of the undamaged twin's lowest modes and the static responses
K₀⁻¹ K_m to the member's own DOFs (which carry the local change exactly in the static
limit): a 30-odd-dimensional problem per reduction, all reductions of a member in one
batched solve (:func:`screen_members`). The best candidates are then solved exactly on
the full model (:func:`localise`).

**Shape changes the twin cannot predict.** To first order a loss ΔK turns mode k's shape
by Σ_j (φ_jᵀ ΔK φ_k) / (λ_k − λ_j) φ_j: a mode with another one close by mixes with it, by
an amount set by their gap and by the neighbour's strain energy in the lost member — both
model-form in a twin whose neighbours Eq. 13 does not tune. So the shape changes of a
tracked mode whose twin has another mode the sensors see within :data:`MIN_SHAPE_GAP`
(10 % in frequency, about 20 % in λ) of it are left out of J (its frequency change stays
in). On the SPEC truss's twin that keeps V1's shapes (its nearest mode 15–18 % away) and
leaves out V2's (its lateral–torsional neighbour 1.7 % away on the nominal model, 5.8 %
after the cross frames' tuning) and V3's (7–8 %; at 120 fps V3 is not used anyway).
Measured on 20 single-member damages drawn at random (tune seed 500; the field world's
exact changes with a 600-s record's errors, ``benchmarks/bench_localisation_limit.py
--random 20 --draw-seed 500 [--min-shape-gap 0]``): with every tracked mode's shapes the
true member is first in 10 of 20, with the rule in 20 of 20. The field world's cause is
its truth model's connection eccentricities (0.25 D at every member end, seeded
directions): with them removed from the truth, all shapes localise every member.

**Members the data cannot tell apart** (a symmetric pair, or members whose changes the
sensors see alike) are reported as one group: two members are grouped when their
predicted changes differ by less than one unit of J at every reduction of the grid —
their sensitivities, scaled by the measurement errors, are collinear and of one size.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy import stats

from trussnb.method.modal_basics import aligned
from trussnb.model.fe import FEModel, modal_analysis

__all__ = ["REDUCTIONS", "MIN_SHAPE_GAP", "MIN_SEEN_SHARE", "DamageModel", "Localisation",
           "damage_model", "screen_members", "exact_changes", "shape_errors_used", "objective",
           "localise", "change_errors", "localise_change"]

#: The screened reductions of a member's E: 0 … 0.95, step 0.01.
REDUCTIONS = np.round(np.arange(0, 96) * 0.01, 2)
#: A tracked mode's shape changes are used only if the twin's nearest other mode is at
#: least this far from it, |f_j / f_k − 1| (the module docstring).
MIN_SHAPE_GAP = 0.10
#: A neighbour counts only if the sensors see it: its shape's norm at the sensors is at
#: least this share of the tracked mode's (mass-normalised modes). Mixing with a mode the
#: sensors do not see (a symmetric tube's lateral twin of a vertical bending mode, which
#: the loss does not couple anyway) cannot change the measured shape.
MIN_SEEN_SHARE = 0.01


@dataclass
class DamageModel:
    """The twin prepared for screening (:func:`damage_model`).

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    model : FEModel
        The frame model.
    sensors : ndarray of int
        Sensor node numbers (1-based).
    E, G, density : float
        The twin's tuned properties [Pa, Pa, kg/m³].
    frequency : ndarray, shape (K,)
        The tracked modes' undamaged frequencies [Hz].
    shapes : ndarray, shape (K, n_sensors)
        Their undamaged vertical sensor shapes [1], unit norm.
    basis : ndarray, shape (n_free, n_ritz)
        The undamaged lowest modes (free DOFs), mass-normalised.
    free : ndarray of bool, shape (n_dof,)
        The unsupported DOFs.
    e_factors : ndarray, shape (n_members,)
        The undamaged twin's factor on each member's E [1] (1 but for a tuned part, e.g.
        the cross frames of :func:`trussnb.method.twin.tune_cross_frames`); a member's
        loss r leaves (1 − r) of its factor.
    neighbour_gap : ndarray, shape (K,)
        Each tracked mode's relative distance to the twin's nearest other mode that the
        sensors see, min |f_j / f_k − 1| [1] (:data:`MIN_SHAPE_GAP`, :data:`MIN_SEEN_SHARE`).
    """

    model: FEModel
    sensors: np.ndarray
    E: float
    G: float
    density: float
    frequency: np.ndarray
    shapes: np.ndarray
    basis: np.ndarray
    free: np.ndarray
    e_factors: np.ndarray = None
    neighbour_gap: np.ndarray = None
    _K0: np.ndarray = None
    _M: np.ndarray = None
    _chol: tuple = None
    _uz: np.ndarray = None
    _screen: tuple = None

    def screen(self) -> tuple[np.ndarray, np.ndarray]:
        """:func:`screen_members` of every member over :data:`REDUCTIONS`, computed once
        (it does not depend on the observations).

        Returns
        -------
        delta : ndarray, shape (n_members, n_r, K)
            Relative frequency changes [1].
        dphi : ndarray, shape (n_members, n_r, K, n_sensors)
            Shape changes [1].
        """
        if self._screen is None:
            self._screen = screen_members(self)
        return self._screen


def _unit(s):
    return s / np.linalg.norm(s, axis=-1, keepdims=True)


def damage_model(model: FEModel, sensors, *, E: float, G: float, density: float,
                 start_shapes=None, n_vertical: int = 3, n_ritz: int = 12,
                 e_factors=None, modes=None) -> DamageModel:
    """The twin (undamaged, its tuned E, G, ρ) ready for :func:`screen_members`.

    Parameters
    ----------
    model : FEModel
        The frame model (the SPEC truss's, or a ``structure.yaml``'s).
    sensors : array_like of int
        Sensor node numbers.
    E, G, density : float
        The twin's properties.
    start_shapes : ndarray, shape (K, n_sensors), optional
        The tracked modes' sensor shapes (a user structure's paired modes): each is the
        twin's mode of most alike sensor shape, the lowest of those alike within 1e-9
        (sensors alias a high mode onto a low one); default the FE classification's
        first ``n_vertical`` vertical modes. Their signs set the tracked shapes' signs.
    n_vertical : int, optional
        Tracked vertical modes without ``start_shapes``.
    n_ritz : int, optional
        Fewest undamaged modes in the screening basis (it holds every one up to
        (1 + 2 × :data:`BAND`) times the highest tracked frequency, and two more).
    e_factors : array_like, shape (n_members,), optional
        The undamaged twin's factor on each member's E (default 1 everywhere).
    modes : array_like of int, shape (K,), optional
        The tracked modes' 0-based indices in the twin's modal analysis (a user
        structure's paired FE modes), instead of finding them by ``start_shapes``.

    Returns
    -------
    DamageModel
        The tracked modes' frequencies [Hz] and unit sensor shapes, the screening
        basis, each tracked mode's relative gap to its nearest seen neighbour, and
        the factorised matrices the screening uses.

    Raises
    ------
    ValueError
        ``e_factors`` of the wrong length or not positive, or a sensor's vertical
        DOF supported.
    """
    sensors = np.asarray(sensors, int)
    base = (np.ones(len(model.ke_el)) if e_factors is None
            else np.asarray(e_factors, float).copy())
    if base.shape != (len(model.ke_el),) or not np.all(base > 0):
        raise ValueError(f"e_factors must be {len(model.ke_el)} positive factors")
    KE, KG, M0 = model.matrices(e_factors=base)
    free = ~model.fixed
    K0 = (E * KE + G * KG)[np.ix_(free, free)]
    M = (density * M0)[np.ix_(free, free)]
    n_all = K0.shape[0]
    m = modal_analysis(model, n_modes=min(60, n_all), E=E, G=G, density=density,
                       matrices=(KE, KG, M0))
    uz = m.shape.sel(node=sensors, dof="uz").values
    seen = np.linalg.norm(uz, axis=1)           # each mode's shape norm at the sensors
    if modes is not None:
        idx = [int(k) for k in modes]
    elif start_shapes is None:
        idx = np.flatnonzero(m.vertical_order.values > 0)[:n_vertical]
    else:                   # the most alike of the modes the sensors see (not a 0/0 one)
        cos = (np.abs(uz @ _unit(np.asarray(start_shapes, float)).T)
               / np.maximum(seen, 1e-300)[:, None])
        cos[seen < MIN_SEEN_SHARE * seen.max()] = -1.0
        idx = [int(np.flatnonzero(c >= c.max() - 1e-9)[0]) for c in cos.T]
    shapes = _unit(uz[idx])
    # the basis: every undamaged mode up to beyond the tracked ones' bands, at least n_ritz
    f_top = (1 + 2 * BAND) * float(m.frequency.values[idx].max())
    n = min(n_all, max(n_ritz, int(np.sum(m.frequency.values <= f_top)) + 2))
    if n <= m.sizes["mode"]:    # the same solve's mass-normalised vectors, free DOFs
        vec = m.shape.values.reshape(m.sizes["mode"], -1)[:n][:, free].T
    else:
        _, vec = scipy.linalg.eigh(K0, M, subset_by_index=[0, n - 1], driver="gvx")
    if start_shapes is not None:
        shapes = aligned(shapes, np.asarray(start_shapes))
    # the sensors' uz rows of the free DOFs
    dof = (sensors - 1) * 6 + 2
    where = -np.ones(model.n_dof, int)
    where[free] = np.arange(free.sum())
    if np.any(where[dof] < 0):
        raise ValueError("a sensor's vertical DOF is supported")
    sel = np.zeros((len(sensors), int(free.sum())))
    sel[np.arange(len(sensors)), where[dof]] = 1.0
    fr = m.frequency.values
    gap = []
    for i in idx:                               # the nearest other mode the sensors see
        near = (np.arange(len(fr)) != i) & (seen >= MIN_SEEN_SHARE * seen[i])
        gap.append(float(np.min(np.abs(fr[near] / fr[i] - 1.0))) if near.any() else np.inf)
    gap = np.array(gap)
    dm = DamageModel(model, sensors, float(E), float(G), float(density),
                     fr[idx], shapes, vec, free, base, gap)
    dm._K0, dm._M, dm._chol, dm._uz = K0, M, scipy.linalg.cho_factor(K0), sel
    return dm


def _member_stiffness(dm: DamageModel, member: int) -> tuple[np.ndarray, np.ndarray]:
    """E K_m on the member's free DOFs: (its free DOF rows, the 12×12-or-less block)."""
    where = -np.ones(dm.model.n_dof, int)
    where[dm.free] = np.arange(dm.free.sum())
    d = where[dm.model.dof_index[member]]
    keep = d >= 0
    return d[keep], dm.E * dm.e_factors[member] * dm.model.ke_el[member][np.ix_(keep, keep)]


#: A tracked mode is looked for within ±15 % of its undamaged frequency (stage 05's
#: bands around the FE prior are as wide).
BAND = 0.15


def _predict(dm: DamageModel, f: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tracked modes among candidates f (…, n), s (…, n_sensors, n): the one of highest
    MAC with the undamaged shape within ±:data:`BAND` of its frequency, as stage 05
    picks it; returns δ (…, K) and Δφ (…, K, n_sensors)."""
    su = _unit(np.swapaxes(s, -1, -2))                        # (…, n, n_sens)
    macs = np.einsum("...ip,kp->...ki", su, dm.shapes) ** 2    # (…, K, n)
    near = np.abs(f[..., None, :] / dm.frequency[:, None] - 1.0) <= BAND
    pick = np.argmax(np.where(near, macs, -1.0), axis=-1)      # (…, K)
    fk = np.take_along_axis(f, pick, axis=-1)
    sk = np.take_along_axis(su, pick[..., None], axis=-2)      # (…, K, n_sens)
    sk = aligned(sk, dm.shapes)
    return fk / dm.frequency - 1.0, sk - dm.shapes


def screen_members(dm: DamageModel, members=None, reductions=REDUCTIONS
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Predicted changes of every member at every reduction, by Rayleigh–Ritz.

    Parameters
    ----------
    dm : DamageModel
        The undamaged twin.
    members : array_like of int, optional
        The members (0-based; default all).
    reductions : array_like of float, optional
        Reductions of the member's E [1].

    Returns
    -------
    delta : ndarray, shape (n_members, n_r, K)
        Relative frequency changes [1].
    dphi : ndarray, shape (n_members, n_r, K, n_sensors)
        Shape changes [1].
    """
    members = np.arange(len(dm.model.ke_el)) if members is None else np.asarray(members)
    r = np.asarray(reductions, float)
    K = len(dm.frequency)
    delta = np.zeros((len(members), len(r), K))
    dphi = np.zeros((len(members), len(r), K, len(dm.sensors)))
    for i, mem in enumerate(members):
        d, Km = _member_stiffness(dm, int(mem))
        B = np.zeros((dm._K0.shape[0], len(d)))
        B[d] = Km
        X = scipy.linalg.cho_solve(dm._chol, B)                 # static responses
        V, _ = np.linalg.qr(np.column_stack([dm.basis, X]))
        Kr0 = V.T @ dm._K0 @ V
        Vd = V[d]
        Kmr = Vd.T @ Km @ Vd
        Mr = V.T @ dm._M @ V
        L = np.linalg.cholesky(0.5 * (Mr + Mr.T))
        Li = np.linalg.inv(L)
        A = Li @ (Kr0[None] - r[:, None, None] * Kmr[None]) @ Li.T
        lam, w = np.linalg.eigh(0.5 * (A + np.swapaxes(A, 1, 2)))
        n_use = lam.shape[1]
        f = np.sqrt(np.clip(lam[:, :n_use], 0, None)) / (2 * np.pi)
        shp = (dm._uz @ V @ Li.T) @ w[:, :, :n_use]               # (n_r, n_sens, n_use)
        delta[i], dphi[i] = _predict(dm, f, shp)
    return delta, dphi


def exact_changes(dm: DamageModel, member: int, reductions) -> tuple[np.ndarray, np.ndarray]:
    """:func:`screen_members`'s predictions of one member by full eigen solves: δ
    (n_r, K) and Δφ (n_r, K, n_sensors).

    Parameters
    ----------
    dm : DamageModel
        The undamaged twin.
    member : int
        The member (0-based).
    reductions : sequence of float
        Reductions of its E [1].

    Returns
    -------
    delta : ndarray, shape (n_r, K)
        Relative frequency changes [1].
    dphi : ndarray, shape (n_r, K, n_sensors)
        Shape changes [1].
    """
    out_d, out_p = [], []
    for r in reductions:
        e = dm.e_factors.copy()
        e[member] *= 1.0 - r
        m = modal_analysis(dm.model, n_modes=dm.basis.shape[1], E=dm.E, G=dm.G,
                           density=dm.density, e_factors=e)
        s = m.shape.sel(node=dm.sensors, dof="uz").values.T       # (n_sens, n)
        d, p = _predict(dm, m.frequency.values, s)
        out_d.append(d)
        out_p.append(p)
    return np.array(out_d), np.array(out_p)


@dataclass(frozen=True)
class Localisation:
    """The ranked candidates of :func:`localise`.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    members : ndarray of int, shape (n,)
        Member positions (0-based in the model's member list), best first.
    reduction : ndarray, shape (n,)
        Each one's best reduction of E [1].
    objective : ndarray, shape (n,)
        Each one's least J [1] (exact eigen solves for the refined ones).
    group : list of ndarray
        For each ranked member, the members the data cannot tell from it (itself
        included).
    interval : tuple of float
        The best member's reduction interval at ``level`` (profile of J).
    profile : ndarray, shape (n_r,)
        J of the best member over :data:`REDUCTIONS` (screen; exact near the
        optimum, where the interval is read).
    level : float
        The interval's level.
    detectable : bool
        Whether the best J is below J at r = 0 by more than χ²₁(level) (a
        change the data show at all).
    n_obs : int
        Observations in J (frequencies and shape components used).
    shapes_used : ndarray of bool, shape (K,)
        Whether each tracked mode's shape changes are in J (not: none given, or the
        twin has another mode within ``min_shape_gap`` of it).
    fits : bool
        Whether the best J is within the 99 % point of χ² with n_obs − 2 degrees
        of freedom: one member's loss explains the changes as well as the errors
        allow (if not, the damage is of another kind, or the errors are larger
        than their standard errors say).
    """

    members: np.ndarray
    reduction: np.ndarray
    objective: np.ndarray
    group: list
    interval: tuple
    profile: np.ndarray
    level: float
    detectable: bool
    n_obs: int = 0
    fits: bool = True
    shapes_used: np.ndarray = None

    def rank_of(self, member: int) -> int:
        """The first rank (1-based) whose group holds ``member``; 0: not ranked.

        Parameters
        ----------
        member : int
            The member (0-based).

        Returns
        -------
        int
            The rank, or 0.
        """
        return next((k + 1 for k, g in enumerate(self.group) if member in g), 0)


def shape_errors_used(dm: DamageModel, sigma_dphi, min_shape_gap: float = MIN_SHAPE_GAP):
    """The shape changes' standard errors (K, n_s) with the rows of the tracked modes
    whose twin has another mode within ``min_shape_gap`` set to inf: the shape changes J
    uses (the module docstring).

    Parameters
    ----------
    dm : DamageModel
        The undamaged twin (its ``neighbour_gap``).
    sigma_dphi : array_like, shape (K, n_s)
        The shape changes' standard errors [1].
    min_shape_gap : float, optional
        The least relative gap [1] to the twin's nearest other mode.

    Returns
    -------
    ndarray, shape (K, n_s)
        The errors, inf on the rows left out.
    """
    sp = np.asarray(sigma_dphi, float)
    if dm.neighbour_gap is None:
        return sp
    return np.where((np.asarray(dm.neighbour_gap) < min_shape_gap)[:, None], np.inf, sp)


def objective(delta, dphi, d_obs, p_obs, sd, sp):
    """J(m, r) of the module docstring (a χ² of the measurement errors) of predictions
    (…, K) and (…, K, n_s) against observations (K,), (K, n_s); a shape component with
    a NaN observation or an infinite error is left out.

    Parameters
    ----------
    delta : ndarray, shape (..., K)
        Predicted relative frequency changes [1].
    dphi : ndarray, shape (..., K, n_s)
        Predicted shape changes [1].
    d_obs : ndarray, shape (K,)
        Observed relative frequency changes [1].
    p_obs : ndarray, shape (K, n_s)
        Observed shape changes [1].
    sd : ndarray, shape (K,)
        Their standard errors [1] (inf: not used).
    sp : ndarray, shape (K, n_s)
        The shape changes' standard errors [1] (inf: not used).

    Returns
    -------
    ndarray, shape (...)
        J [1].
    """
    use = np.isfinite(p_obs) & np.isfinite(sp)
    pj = np.where(use, (dphi - np.nan_to_num(p_obs)) / np.where(use, sp, 1.0), 0.0)
    return np.sum(((delta - d_obs) / sd) ** 2, axis=-1) + np.sum(pj ** 2, axis=(-1, -2))


def localise(dm: DamageModel, delta_obs, dphi_obs, sigma_delta, sigma_dphi, *,
             level: float, n_refine: int, members=None, reductions=REDUCTIONS,
             n_ranked: int = 10, min_shape_gap: float = MIN_SHAPE_GAP) -> Localisation:
    """Rank the members by how well one stiffness loss in each explains the changes.

    Parameters
    ----------
    dm : DamageModel
        The undamaged twin (:func:`damage_model`).
    delta_obs : array_like, shape (K,)
        Measured relative frequency changes f_damaged / f_undamaged − 1 [1].
    dphi_obs : array_like, shape (K, n_sensors)
        Measured shape changes [1] (NaN: a sensor not measured).
    sigma_delta : array_like, shape (K,)
        Their standard errors [1].
    sigma_dphi : array_like, shape (K, n_sensors)
        The shape changes' standard errors [1] (inf: not used).
    level : float
        Level of the interval and of the "cannot tell apart" threshold (a case's
        ``localisation.level``).
    n_refine : int
        Best candidates re-solved exactly (full eigen solves near their best r;
        ``localisation.n_refine``).
    members : array_like of int, optional
        Member positions screened (default all).
    reductions : array_like, optional
        The reduction grid (default :data:`REDUCTIONS`).
    n_ranked : int, optional
        Candidates returned.
    min_shape_gap : float, optional
        A tracked mode's shape changes are left out where the twin's nearest other mode
        is closer than this (:data:`MIN_SHAPE_GAP`; 0 keeps them all).

    Returns
    -------
    Localisation
    """
    d_obs, p_obs = np.asarray(delta_obs, float), np.asarray(dphi_obs, float)
    sd, sp = np.asarray(sigma_delta, float), np.asarray(sigma_dphi, float)
    sp = shape_errors_used(dm, sp, min_shape_gap)
    r = np.asarray(reductions, float)
    if members is None and np.array_equal(r, REDUCTIONS):
        members = np.arange(len(dm.model.ke_el))
        delta, dphi = dm.screen()
    else:
        members = np.arange(len(dm.model.ke_el)) if members is None else np.asarray(members)
        delta, dphi = screen_members(dm, members, r)
    J = objective(delta, dphi, d_obs, p_obs, sd, sp)              # (n_m, n_r)
    best_r = np.argmin(J, axis=1)
    Jmin = J[np.arange(len(members)), best_r]
    order = np.argsort(Jmin)
    # the best few: exact solves around their screened optimum
    exact = {}
    for i in order[:n_refine]:
        got: dict[int, float] = {}
        lo, hi = max(0, best_r[i] - 3), min(len(r), best_r[i] + 4)
        for _ in range(4):                 # walk on while the optimum is at the window's edge
            todo = [k for k in range(lo, hi) if k not in got]
            if todo:
                de, pe = exact_changes(dm, int(members[i]), r[todo])
                got.update(zip(todo, objective(de, pe, d_obs, p_obs, sd, sp)))
            k = min(got, key=got.get)
            if 0 < k == lo:
                lo, hi = max(0, lo - 4), lo
            elif k == hi - 1 < len(r) - 1:
                lo, hi = hi, min(len(r), hi + 4)
            else:
                break
        exact[i] = (float(got[k]), float(r[k]))
    Jbest = np.array([exact[i][0] if i in exact else Jmin[i] for i in range(len(members))])
    rbest = np.array([exact[i][1] if i in exact else r[best_r[i]] for i in range(len(members))])
    order = np.argsort(Jbest)
    chi = stats.chi2.ppf(level, 1)
    top = order[:max(n_ranked, 20)]
    # members the data cannot tell apart: predictions within one unit of J everywhere
    use = np.isfinite(p_obs) & np.isfinite(sp)

    def scaled(i):
        a = delta[i] / sd
        b = np.where(use, dphi[i] / np.where(use, sp, 1.0), 0.0)
        return np.concatenate([a, b.reshape(len(r), -1)], axis=1)
    pred = {i: scaled(i) for i in top}
    groups = []
    for i in order[:n_ranked]:
        same = [int(members[j]) for j in top
                if j == i or np.max(np.sum((pred[i] - pred[j]) ** 2, axis=1)) < 1.0]
        groups.append(np.array(sorted(same)))
    b = order[0]
    prof = J[b].copy()
    # the interval from exact solves where the screened profile is near its minimum
    near = np.flatnonzero(prof <= prof.min() + 4 * chi)
    k0 = int(np.argmin(np.abs(r - rbest[b])))
    near = np.union1d(near, np.arange(max(0, k0 - 2), min(len(r), k0 + 3)))
    if len(near) > 16:
        near = near[::int(np.ceil(len(near) / 16))]
    de, pe = exact_changes(dm, int(members[b]), r[near])
    prof[near] = objective(de, pe, d_obs, p_obs, sd, sp)
    Jb = min(float(prof.min()), float(Jbest[b]))
    inside = r[near][prof[near] <= Jb + chi]
    if not len(inside):
        inside = np.array([rbest[b]])
    J0 = float(objective(np.zeros_like(d_obs), np.zeros_like(p_obs), d_obs, p_obs, sd, sp))
    n_obs = int(np.sum(np.isfinite(d_obs) & np.isfinite(sd)) + np.sum(use))
    fits = bool(Jbest[b] <= stats.chi2.ppf(0.99, max(n_obs - 2, 1)))
    return Localisation(members[order[:n_ranked]], rbest[order[:n_ranked]],
                        Jbest[order[:n_ranked]], groups,
                        (float(inside.min()), float(inside.max())), prof, float(level),
                        bool(J0 - Jbest[b] > chi), n_obs, fits,
                        (np.isfinite(p_obs) & np.isfinite(sp)).any(axis=1))


def change_errors(test, use, *, columns=None, use_shapes: bool = True,
                  dm: DamageModel | None = None, min_shape_gap: float = MIN_SHAPE_GAP):
    """The standard errors J weighs a change test's observations by: (σ_δ (K,), σ_φ
    (K, n_s)), inf where not used — a mode not in ``use`` (its band reaches the Nyquist
    frequency), every shape without ``use_shapes``, and (given the twin ``dm``) the shapes
    of a mode with a close neighbour (:func:`shape_errors_used`).

    Parameters
    ----------
    test : trussnb.method.detection.ChangeTest
        The damaged case's changes against the undamaged case's, with their errors.
    use : array_like of bool, shape (K,)
        The tested modes.
    columns : array_like of bool, optional
        The sensors (columns of the shape changes) the twin has (default all).
    use_shapes : bool, optional
        Weigh the shape changes (False: every σ_φ inf).
    dm : DamageModel, optional
        The twin, to leave out the shapes of modes with a close neighbour.
    min_shape_gap : float, optional
        That neighbour's least relative gap [1] (:func:`shape_errors_used`).

    Returns
    -------
    sigma_delta : ndarray, shape (K,)
        The frequency changes' standard errors [1].
    sigma_dphi : ndarray, shape (K, n_s)
        The shape changes' standard errors [1].
    """
    use = np.asarray(use, bool)
    cols = slice(None) if columns is None else np.asarray(columns, bool)
    sp = np.asarray(test.shape_change_se, float)[:, cols]
    if not use_shapes:
        sp = np.full(sp.shape, np.inf)
    sp = np.where(use[:, None], sp, np.inf)
    if dm is not None:
        sp = shape_errors_used(dm, sp, min_shape_gap)
    return np.where(use, test.frequency_change_se, np.inf), sp


def localise_change(dm: DamageModel, test, use, *, columns=None, use_shapes: bool = True,
                    **kwargs) -> Localisation:
    """:func:`localise` on a change test's observations (:func:`change_errors`): as stage
    06b runs it, and the evaluation of :mod:`trussnb.evaluate.damage_study` the same way.
    ``kwargs`` go to :func:`localise` (``level``, ``n_refine``, ``min_shape_gap`` …).

    Parameters
    ----------
    dm : DamageModel
        The undamaged twin.
    test : trussnb.method.detection.ChangeTest
        The damaged case's changes with their errors.
    use : array_like of bool, shape (K,)
        The tested modes.
    columns : array_like of bool, optional
        The sensors the twin has (default all).
    use_shapes : bool, optional
        Weigh the shape changes.
    **kwargs
        Passed on to :func:`localise` (``level`` and ``n_refine`` are needed).

    Returns
    -------
    Localisation
        The members ranked.
    """
    cols = slice(None) if columns is None else np.asarray(columns, bool)
    sd, sp = change_errors(test, use, columns=columns, use_shapes=use_shapes)
    return localise(dm, test.frequency_change, np.asarray(test.shape_change)[:, cols], sd, sp,
                    **kwargs)

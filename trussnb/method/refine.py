"""GA refinement of the picked points (the paper's Eq. 5, §3.2).

Every picked pixel coordinate may move by up to ±``bound_px``; a genetic
algorithm (pymoo's GA: population 200, simulated-binary crossover with rate
0.8, polynomial mutation in the paper's setting) minimises

    f(û, v̂) = sqrt( 1/N Σ_i ‖P_i − P_est,i‖² )                      (Eq. 5)

where P_est,i is the inverse projection (Eq. 4) of the moved pixel with the
projective depth of the nominal point P_i, and S is recomputed by the DLT
from the moved points. The refined points serve as references for tracking.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.callback import Callback
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.optimize import minimize
from trussnb.io.progress import bar as progress_bar

from trussnb.method.calibration import backprojection_error, check_points

__all__ = ["eq5_objective", "RefineResult", "refine_points"]


def eq5_objective(uv: np.ndarray, xyz: np.ndarray) -> float:
    """Eq. 5: RMS physical error of the inverse projection from (uv, xyz) [m].

    S is the DLT of (uv, xyz) themselves (:func:`backprojection_error`).

    Parameters
    ----------
    uv : array_like, shape (n, 2)
        Pixel positions [px], (u column, v row), n ≥ 6.
    xyz : array_like, shape (n, 3)
        Nominal physical coordinates P_i [m].

    Returns
    -------
    f : float
        The RMS error sqrt(1/N Σ_i ‖P_i − P_est,i‖²) [m].
    """
    e = backprojection_error(uv, xyz)
    return float(np.sqrt(np.mean(e**2)))


class _Eq5(Problem):
    def __init__(self, uv0, xyz, bound):
        n = uv0.size
        super().__init__(n_var=n, n_obj=1, xl=-bound * np.ones(n), xu=bound * np.ones(n))
        self.uv0, self.xyz = uv0, xyz

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.array([[eq5_objective(self.uv0 + x.reshape(self.uv0.shape), self.xyz)]
                             for x in X])


class _Recorder(Callback):
    def __init__(self, bar):
        super().__init__()
        self.best: list[float] = []
        self.bar = bar

    def notify(self, algorithm):
        self.best.append(float(algorithm.opt.get("F").min()))
        self.bar.update(1)
        self.bar.set_postfix(rms_mm=f"{1e3 * self.best[-1]:.4f}")


@dataclass(frozen=True)
class RefineResult:
    """Refined points and the GA's record.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    uv : ndarray, shape (n, 2)
        Refined pixel coordinates [px], (u column, v row).
    offset : ndarray, shape (n, 2)
        Offset uv − picked [px].
    history : ndarray, shape (n_gen,)
        Best Eq. 5 value per generation [m].
    initial, final : float
        Eq. 5 of the picked and of the refined points [m].
    settings : dict
        The GA's settings.
    """

    uv: np.ndarray
    offset: np.ndarray
    history: np.ndarray
    initial: float
    final: float
    settings: dict


def refine_points(uv: np.ndarray, xyz: np.ndarray, *, pop_size: int, n_gen: int,
                  crossover_prob: float, bound_px: float, seed: int = 0,
                  labels=None, image_size=None, progress: bool = True) -> RefineResult:
    """Refine picked points by the GA on Eq. 5.

    The initial population holds the picked points themselves (offset 0) and
    uniform samples in the bounds, so the result is never worse than the
    picked points.

    Parameters
    ----------
    uv : array_like, shape (n, 2)
        Picked pixel coordinates [px], (u column, v row).
    xyz : array_like, shape (n, 3)
        Nominal coordinates [m].
    pop_size : int
        GA population size [1] (the paper: 200; ``calibration.ga_pop_size``).
    n_gen : int
        Number of GA generations [1] (the paper: –; ``calibration.ga_generations``).
    crossover_prob : float
        Simulated-binary crossover probability [1] (the paper: 0.8;
        ``calibration.ga_crossover``).
    bound_px : float
        Every coordinate may move within ±bound_px [px] (``calibration.ga_bound_px``).
    seed : int, optional
        The GA's seed (same seed, same result).
    labels : sequence of str, optional
        Point names for the error messages of :func:`check_points`.
    image_size : tuple of int, optional
        (width, height) [px]; if given, picked points outside the image are an
        error.
    progress : bool, optional
        Show a progress bar over the generations.

    Returns
    -------
    result : RefineResult
        Refined points, offsets, Eq. 5 history [m] and the GA's settings.

    Raises
    ------
    CalibrationError
        The picked point set fails :func:`check_points`.
    """
    uv, xyz = check_points(uv, xyz, labels=labels, image_size=image_size)
    problem = _Eq5(uv, xyz, float(bound_px))
    rng = np.random.default_rng(seed)
    init = rng.uniform(-bound_px, bound_px, (pop_size, uv.size))
    init[0] = 0.0
    algorithm = GA(pop_size=pop_size, sampling=init, crossover=SBX(prob=crossover_prob, eta=15),
                   mutation=PM(eta=20), eliminate_duplicates=True)
    with progress_bar(total=n_gen, desc="GA (Eq. 5)", unit="gen", progress=progress) as bar:
        rec = _Recorder(bar)
        res = minimize(problem, algorithm, ("n_gen", n_gen), seed=seed, callback=rec,
                       verbose=False)
    offset = np.asarray(res.X, float).reshape(uv.shape)
    settings = {"pop_size": pop_size, "n_gen": n_gen, "crossover_prob": crossover_prob,
                "bound_px": bound_px, "seed": seed, "crossover": "SBX(eta=15)",
                "mutation": "PM(eta=20)"}
    return RefineResult(uv + offset, offset, np.array(rec.best), eq5_objective(uv, xyz),
                        float(res.F[0]), settings)

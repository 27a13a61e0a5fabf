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
    """Eq. 5: RMS physical error of the inverse projection from (uv, xyz) [m]."""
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

    uv : (n, 2) refined pixel coordinates; offset : uv − picked (px);
    history : best Eq. 5 value per generation [m]; initial, final : Eq. 5 of
    the picked and of the refined points [m]; settings : the GA's settings.
    """

    uv: np.ndarray
    offset: np.ndarray
    history: np.ndarray
    initial: float
    final: float
    settings: dict


def refine_points(uv: np.ndarray, xyz: np.ndarray, *, pop_size: int = 200, n_gen: int = 100,
                  crossover_prob: float = 0.8, bound_px: float = 10.0, seed: int = 0,
                  labels=None, image_size=None, progress: bool = True) -> RefineResult:
    """Refine picked points by the GA on Eq. 5.

    Parameters
    ----------
    uv : (n, 2) picked pixel coordinates; xyz : (n, 3) nominal coordinates [m].
    pop_size, n_gen, crossover_prob : GA settings (the paper: 200, –, 0.8).
    bound_px : every coordinate may move within ±bound_px.
    seed : the GA's seed (same seed, same result).

    The initial population holds the picked points themselves (offset 0) and
    uniform samples in the bounds, so the result is never worse than the
    picked points.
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

"""Twin tuning: the scaled solution against direct eigen solves, recovery, ties."""
import numpy as np
import pytest

from trussnb.model.fe import FEModel
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss
from trussnb.method.twin import (GRID, brute_force_objective, exhaustive_search, objective,
                          sweep_shear_ratio, vertical_modes_at)


#: The SPEC truss's nominal material, which the twin's factors multiply.
NOMINAL = dict(E=YOUNGS_MODULUS, G=SHEAR_MODULUS, density=DENSITY)

@pytest.fixture(scope="module")
def setup():
    truss = build_truss()
    model = FEModel.from_truss(truss)
    sens = truss.sensor_nodes
    return model, sens, model.matrices(), sweep_shear_ratio(model, sens, **NOMINAL)


def test_scaled_solution_equals_direct_eigen_solve(setup):
    model, sens, mats, sw = setup
    rng = np.random.default_rng(4)
    f_exp, phi = vertical_modes_at(model, sens, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                                   density=DENSITY, matrices=mats)
    phi = phi + 0.05 * rng.normal(size=phi.shape)          # some shape misfit
    for _ in range(6):
        a, b, c = rng.choice(GRID, 3)
        J_direct, f_direct = brute_force_objective(model, sens, f_exp * 1.02, phi, a, b, c,
                                                   matrices=mats, **NOMINAL,
                                                   reference_shapes=sw.mode_shapes(c / a))
        f_scaled = np.sqrt(a / b) * sw.frequencies(c / a)
        J_scaled = float(objective(f_scaled, sw.mode_shapes(c / a), f_exp * 1.02, phi))
        np.testing.assert_allclose(f_scaled, f_direct, rtol=1e-6)
        assert J_scaled == pytest.approx(J_direct, rel=1e-6)


def test_search_recovers_known_factors(setup):
    model, sens, mats, sw = setup
    a, b, c = 1.083, 0.987, 1.121
    f_exp, phi = vertical_modes_at(model, sens, E=a * YOUNGS_MODULUS, G=c * SHEAR_MODULUS,
                                   density=b * DENSITY, matrices=mats)
    res = exhaustive_search(sw, f_exp, phi)
    assert res.J < 1e-10
    assert any(np.allclose(t, [a, b, c]) for t in res.ties)
    assert res.ratio_E_rho == pytest.approx(a / b, rel=1e-3)
    # every tie has the same E/ρ and G/E: the problem identifies only those
    np.testing.assert_allclose(res.ties[:, 0] / res.ties[:, 1], a / b, rtol=2e-3)


def test_points_with_the_same_ratios_tie(setup):
    """J depends on (a/b, c/a) only: (a, b, c) and k·(a, b, c) tie exactly; with
    the same E/ρ and the same G factor but another E, J moves only a little
    (G barely moves the vertical modes)."""
    model, sens, mats, sw = setup
    f_exp, phi = vertical_modes_at(model, sens, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                                   density=DENSITY, matrices=mats)
    J = [brute_force_objective(model, sens, f_exp * 1.01, phi, a, b, c, matrices=mats,
                               **NOMINAL)[0]
         for a, b, c in ((1.0, 1.0, 1.05), (1.1, 1.1, 1.155), (1.1, 1.1, 1.05))]
    assert J[0] == pytest.approx(J[1], rel=1e-9)
    assert J[2] != pytest.approx(J[0], rel=1e-9)
    assert J[2] == pytest.approx(J[0], rel=0.2)


@pytest.mark.slow
def test_same_optimum_as_brute_force_on_a_coarse_subgrid(setup):
    """Brute force (a direct eigen solve at every point) on a 6³ sub-grid finds
    the optimum the scaled search finds on the same sub-grid."""
    model, sens, mats, sw = setup
    f_exp, phi = vertical_modes_at(model, sens, E=1.07 * YOUNGS_MODULUS,
                                   G=1.0 * SHEAR_MODULUS, density=1.02 * DENSITY, matrices=mats)
    f_exp = f_exp * np.array([1.004, 0.996, 1.002])   # an imperfect "measurement"
    sub = GRID[::50]                                   # 0.95, 1.00, …, 1.20
    fast = exhaustive_search(sw, f_exp, phi, grid=sub)
    J = np.array([[[brute_force_objective(model, sens, f_exp, phi, a, b, c, matrices=mats,
                                          **NOMINAL,
                                          reference_shapes=sw.mode_shapes(c / a))[0]
                    for c in sub] for b in sub] for a in sub])
    i = np.unravel_index(np.argmin(J), J.shape)
    assert J.min() == pytest.approx(fast.J, rel=1e-6)
    assert any(np.allclose(t, [sub[i[0]], sub[i[1]], sub[i[2]]]) for t in fast.ties)

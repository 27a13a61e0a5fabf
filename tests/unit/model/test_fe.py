"""FE model: element accuracy, rigid-body modes, mass, the truss's dynamics."""
import numpy as np
import pytest

from trussnb.model.fe import FEModel, modal_analysis
from trussnb.model.structure import (BAY_LENGTH, DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS,
                               build_truss, tube_section)


def test_simply_supported_beam_matches_euler_bernoulli():
    """f_n = (n π)² / (2 π L²) · sqrt(E I / (ρ A)) for a pinned–pinned beam."""
    L, n_el = 3.0, 24
    xyz = np.c_[np.linspace(0, L, n_el + 1), np.zeros(n_el + 1), np.zeros(n_el + 1)]
    conn = np.c_[np.arange(1, n_el + 1), np.arange(2, n_el + 2)]
    fixed = np.zeros(6 * (n_el + 1), bool)
    fixed[[0, 1, 2, 3]] = True                 # pin + torsion restraint at x = 0
    fixed[6 * n_el + 1:6 * n_el + 3] = True    # roller at x = L
    sec = tube_section()
    model = FEModel.from_geometry(xyz, conn, sec, fixed)
    modes = modal_analysis(model, n_modes=12)
    f = modes.frequency.values
    # circular section: each bending frequency appears twice (y and z)
    bending = np.sort(f)[[0, 2, 4]]
    assert np.allclose(np.sort(f)[[0, 2, 4]], np.sort(f)[[1, 3, 5]], rtol=1e-8)
    exact = [(k * np.pi) ** 2 / (2 * np.pi * L**2)
             * np.sqrt(YOUNGS_MODULUS * sec.second_moment / (DENSITY * sec.area))
             for k in (1, 2, 3)]
    np.testing.assert_allclose(bending, exact, rtol=5e-3)


@pytest.fixture(scope="module")
def free_model():
    return FEModel.from_truss(build_truss(), supported=False)


def test_free_truss_has_six_rigid_body_modes(free_model):
    modes = modal_analysis(free_model, n_modes=8)
    f = modes.frequency.values
    assert np.all(f[:6] < 1e-3 * f[6])
    assert f[6] > 1.0  # the first elastic mode is a real vibration


def test_matrices_symmetric_mass_positive_definite_and_total(free_model):
    KE, KG, M0 = free_model.matrices()
    for A in (KE, KG, M0):
        np.testing.assert_allclose(A, A.T, atol=1e-12 * np.abs(A).max())
    np.linalg.cholesky(M0)  # raises if not positive definite
    truss = build_truss()
    expected = DENSITY * tube_section().area * truss.lengths().sum()
    # the mass seen by a rigid translation, in each direction, is Σ ρ A L
    for d in range(3):
        r = np.zeros(free_model.n_dof)
        r[d::6] = 1.0
        assert DENSITY * r @ M0 @ r == pytest.approx(expected, rel=1e-12)
    assert free_model.total_mass() == pytest.approx(expected, rel=1e-12)
    # and Σ ρ A L by hand: 160 members of three lengths
    n_bay = 2 * (14 + 12) + 15 + 13          # chords + transverse members (one bay long)
    n_ver = 2 * 13                           # verticals (0.4 m)
    n_diag = 2 * (2 + 12)                    # end posts and diagonals (bay × height)
    n_brace = 14 + 12                        # lateral bracing (bay × width)
    hand = (n_bay * BAY_LENGTH + n_ver * 0.4 + n_diag * np.hypot(BAY_LENGTH, 0.4)
            + n_brace * np.hypot(BAY_LENGTH, 0.3937)) * DENSITY * tube_section().area
    assert expected == pytest.approx(hand, rel=1e-12)


@pytest.fixture(scope="module")
def nominal():
    model = FEModel.from_truss(build_truss())
    return model, model.matrices()


def test_supported_truss_vertical_modes(nominal):
    model, mats = nominal
    modes = modal_analysis(model, n_modes=20, matrices=mats)
    vert = modes.frequency.values[modes.vertical_order.values > 0]
    assert 7.5 < vert[0] < 8.5                  # SPEC: first vertical near 8 Hz
    assert len(vert[vert < 60.0]) >= 3         # three vertical modes below 60 Hz
    assert 24.0 < vert[1] < 29.0
    # a lateral-torsional mode lies below the first vertical one
    assert modes.frequency.values[0] < vert[0]
    assert modes.vertical_order.values[0] == 0
    # mass normalisation
    free = ~model.fixed
    phi = modes.shape.values.reshape(len(modes.mode), -1)[:, free]
    M = DENSITY * mats[2][np.ix_(free, free)]
    np.testing.assert_allclose(phi @ M @ phi.T, np.eye(len(phi)), atol=1e-9)


def _f1(model, mats, factors=None):
    m = modal_analysis(model, n_modes=12, e_factors=factors,
                       matrices=None if factors is not None else mats)
    return float(m.frequency.values[m.vertical_order.values == 1][0])


def test_damage_bottom_chord_lowers_first_vertical_frequency(nominal):
    model, mats = nominal
    f0 = _f1(model, mats)
    f_chord = _f1(model, mats, model.damage_factors(4, 0.6))   # bottom chord of bay 6
    f_vert = _f1(model, mats, model.damage_factors(19, 0.6))   # vertical at mid-span
    assert (f0 - f_chord) / f0 > 0.01
    assert abs(f0 - f_vert) / f0 < 0.002
    with pytest.raises(ValueError, match="captured region"):
        model.damage_factors(30, 0.5)


def test_eigenvalue_scaling_identity(nominal):
    model, mats = nominal
    base = modal_analysis(model, n_modes=15, matrices=mats).frequency.values ** 2
    a, b = 1.137, 0.962
    scaled = modal_analysis(model, n_modes=15, matrices=mats, E=a * YOUNGS_MODULUS,
                            G=a * SHEAR_MODULUS, density=b * DENSITY).frequency.values ** 2
    np.testing.assert_allclose(scaled, a / b * base, rtol=1e-10)

"""Damage localisation (issue 18, item 3) on exact FE modes.

The "measured" changes are the exact eigen solution of the SPEC truss with one member's
E reduced — full solves, not the screen's Rayleigh–Ritz — so the screen's approximation
and the refinement are both tested. A symmetric beam whose mirror members change the
frequencies alike returns them as one group.
"""
import numpy as np
import pytest

from trussnb.io.params import schema_defaults
from trussnb.method import localisation
from trussnb.method.cross_frames import cross_frame_factors
from trussnb.method.localisation import (MIN_SHAPE_GAP, REDUCTIONS, damage_model,
                                         exact_changes, localise, screen_members)
from trussnb.model.fe import FEModel, modal_analysis
from trussnb.model.structure import build_truss
from trussnb.model.structure_file import read_structure

SIGMA_F, SIGMA_PHI = 0.002, 0.005     # 0.2 % in frequency, 0.005 per shape component
#: The pipeline's interval level and exact re-solves (the schema's localisation.*).
LEVEL, N_REFINE = (schema_defaults()[f"localisation.{k}"] for k in ("level", "n_refine"))


@pytest.fixture(scope="module")
def truss_twin():
    t = build_truss()
    model = FEModel.from_truss(t)
    from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS

    dm = damage_model(model, t.sensor_nodes, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                      density=DENSITY)
    dm.screen()                 # once for the module: every localise below reuses it
    return t, model, dm


@pytest.fixture(scope="module")
def exact_once():
    """:func:`localise`'s exact eigen solves, each (twin, member, reduction) solved once for
    the module and then reused: a case's refinement window and its interval's solves
    overlap. The reused values are the solver's own, bit for bit (a solve is
    deterministic), so no result changes; the twins are kept, so no id is reused."""
    solve, cache = localisation.exact_changes, {}

    def once(dm, member, reductions):
        done = cache.setdefault(id(dm), (dm, {}))[1]
        key = [(int(member), float(r)) for r in reductions]
        todo = [r for (_, r) in key if (int(member), r) not in done]
        if todo:
            d, p = solve(dm, member, todo)
            done.update({(int(member), r): (a, b) for r, a, b in zip(todo, d, p)})
        return np.array([done[k][0] for k in key]), np.array([done[k][1] for k in key])

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(localisation, "exact_changes", once)
        yield cache


def _observed(dm, model, sensors, member, reduction):
    """Exact changes of the tracked modes: a full eigen solve, picked as stage 05 does."""
    from trussnb.method.localisation import _predict

    e = np.ones(len(model.ke_el))
    e[member] = 1.0 - reduction
    m = modal_analysis(model, n_modes=dm.basis.shape[1], E=dm.E, G=dm.G,
                       density=dm.density, e_factors=e)
    return _predict(dm, m.frequency.values, m.shape.sel(node=sensors, dof="uz").values.T)


def test_the_screen_matches_exact_solves(truss_twin):
    t, model, dm = truss_twin
    mem = t.member_by_index(5)
    delta, dphi = screen_members(dm, [mem])
    for r in (0.3, 0.6):
        d, p = _observed(dm, model, t.sensor_nodes, mem, r)
        k = int(round(r * 100))
        np.testing.assert_allclose(delta[0, k], d, rtol=0.02, atol=2e-5)
        assert np.abs(dphi[0, k] - p).max() < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("index", range(1, 30))
def test_every_captured_member_is_found(truss_twin, exact_once, index):
    """The observations are the twin's own model: no model-form error, so every mode's
    shape changes are used (min_shape_gap 0; the default's rule is tested below).

    The screen ranks every one of these 58 losses' member first (or in the first group),
    so one exact refinement (``n_refine=1``) gives the result: refining the next two as
    well (``n_refine=3``, as this test did) gave the same members, reductions, intervals,
    objectives and groups in all 58 with twice the exact solves (and, solving each again
    every time, six times this test's time). Refining several candidates is tested
    below (``n_refine=3``)."""
    t, model, dm = truss_twin
    mem = t.member_by_index(index)
    for r in (0.3, 0.6):
        d, p = _observed(dm, model, t.sensor_nodes, mem, r)
        loc = localise(dm, d, p, np.full(3, SIGMA_F), np.full(p.shape, SIGMA_PHI), n_refine=1,
                       min_shape_gap=0.0, level=LEVEL)
        assert mem in loc.group[0], (index, r, loc.members[:3])
        assert abs(loc.reduction[0] - r) <= 0.011
        assert loc.interval[0] - 0.011 <= r <= loc.interval[1] + 0.011
        assert loc.detectable and loc.objective[0] < 1e-3 and loc.fits


def _beam(tmp_path, n_el=12, L=6.0, *, torsion=False):
    """A simply supported beam bending in the x–z plane only (uy, rx, rz held at every
    node), so its bending modes are not the tube's degenerate y/z pairs; ``torsion``:
    free to twist (rx held at node 1 only), so it has torsional modes, which vertical
    sensors on its axis do not see."""
    nodes = "\n".join(f"  {k + 1}: [{L * k / n_el}, 0.0, 0.0]" for k in range(n_el + 1))
    members = "\n".join(f"  - [{k + 1}, {k + 2}]" for k in range(n_el))
    held = "uy, rz" if torsion else "uy, rx, rz"
    sup = [f"  {k + 1}: [{held}]" for k in range(n_el + 1)]
    sup[0] = "  1: [ux, uy, uz, rx, rz]"
    sup[-1] = f"  {n_el + 1}: [uy, uz, {held.replace('uy, ', '')}]"
    p = tmp_path / "beam.yaml"
    p.write_text("units: SI\nmaterial: {E: 2.1e11, G: 8.1e10, density: 7850.0}\n"
                 "section: {outer_diameter: 0.06, inner_diameter: 0.05}\n"
                 f"nodes:\n{nodes}\nmembers:\n{members}\nsupports:\n" + "\n".join(sup) + "\n")
    return read_structure(p)


def test_mirror_members_seen_alike_are_one_group(tmp_path):
    """A simply supported beam, sensors symmetric about midspan, frequencies alone: a
    loss in element 3 and in its mirror element 10 change every frequency alike, so
    the result is their group, not a guess between them."""
    st = _beam(tmp_path)
    model = st.fe_model()
    sensors = np.arange(2, 13)                         # every inner node
    fe = modal_analysis(model, n_modes=12, E=st.E, G=st.G, density=st.density)
    z = fe.shape.sel(node=sensors, dof="uz").values
    x = fe.shape.sel(node=sensors, dof="ux").values
    bend = [k for k in range(12) if np.sum(z[k] ** 2) > 10 * np.sum(x[k] ** 2)][:3]
    # Euler–Bernoulli: the bending frequencies go as 1 : 4 : 9
    np.testing.assert_allclose(fe.frequency.values[bend] / fe.frequency.values[bend[0]],
                               [1, 4, 9], rtol=0.02)
    dm = damage_model(model, sensors, E=st.E, G=st.G, density=st.density,
                      start_shapes=z[bend] / np.linalg.norm(z[bend], axis=1, keepdims=True))
    mem, mirror = 2, 9                                 # elements 3 and 10 (0-based)
    from trussnb.method.localisation import _predict

    e = np.ones(len(model.ke_el))
    e[mem] = 0.6
    m = modal_analysis(model, n_modes=dm.basis.shape[1], E=st.E, G=st.G, density=st.density,
                       e_factors=e)
    d, p = _predict(dm, m.frequency.values, m.shape.sel(node=sensors, dof="uz").values.T)
    loc = localise(dm, d, np.full(p.shape, np.nan), np.full(3, SIGMA_F),
                   np.full(p.shape, np.inf), level=LEVEL, n_refine=N_REFINE)
    assert set(loc.group[0]) >= {mem, mirror}
    assert set(loc.members[:2]) == {mem, mirror}
    assert abs(loc.reduction[0] - 0.4) <= 0.011
    # with the shapes the sensors tell them apart
    loc2 = localise(dm, d, p, np.full(3, SIGMA_F), np.full(p.shape, SIGMA_PHI), level=LEVEL,
                    n_refine=N_REFINE)
    assert loc2.members[0] == mem and mirror not in loc2.group[0]


def test_no_change_is_not_detectable(truss_twin):
    t, model, dm = truss_twin
    loc = localise(dm, np.zeros(3), np.zeros((3, 16)), np.full(3, SIGMA_F),
                   np.full((3, 16), SIGMA_PHI), level=LEVEL, n_refine=N_REFINE)
    assert not loc.detectable and loc.reduction[0] <= 0.05
    assert len(REDUCTIONS) == 96 and REDUCTIONS[-1] == 0.95


def test_a_close_neighbour_makes_a_shape_change_depend_on_the_neighbours_place(truss_twin):
    """Why the shape changes of a mode with a close neighbour are left out: to first order
    a loss mixes mode k with mode j by (φ_jᵀ ΔK φ_k) / (λ_k − λ_j). The SPEC twin's V2 has
    its lateral–torsional neighbour 1.7 % away; V1's nearest mode is 18 % away. Moving the
    neighbour (the cross frames' E × 1.1, 1.2: V2 itself moves < 0.1 %) must change V2's
    predicted shape change by a large share of itself, and V1's hardly."""
    t, model, dm = truss_twin
    assert dm.neighbour_gap[1] < MIN_SHAPE_GAP < dm.neighbour_gap[0]
    for cf in (1.1, 1.2):
        moved = damage_model(model, t.sensor_nodes, E=dm.E, G=dm.G, density=dm.density,
                             e_factors=cross_frame_factors(model, cf))
        assert abs(moved.frequency[1] / dm.frequency[1] - 1) < 1e-3
        for index in (2, 5, 11):
            mem = t.member_by_index(index)
            _, p0 = exact_changes(dm, mem, [0.5])
            _, p1 = exact_changes(moved, mem, [0.5])
            rel = np.linalg.norm(p1[0] - p0[0], axis=1) / np.linalg.norm(p0[0], axis=1)
            assert rel[1] > 0.4, (cf, index, rel)
            assert rel[0] < 0.03, (cf, index, rel)


def test_shapes_of_a_mode_with_a_close_neighbour_are_left_out(truss_twin):
    t, model, dm = truss_twin
    m = modal_analysis(model, n_modes=40, E=dm.E, G=dm.G, density=dm.density)
    f = m.frequency.values
    gaps = [np.min(np.abs(np.delete(f, k) / f[k] - 1)) for k in
            (int(np.argmin(np.abs(f - fk))) for fk in dm.frequency)]
    np.testing.assert_allclose(dm.neighbour_gap, gaps, rtol=1e-6)
    mem = t.member_by_index(5)
    d, p = _observed(dm, model, t.sensor_nodes, mem, 0.5)
    sd, sp = np.full(3, SIGMA_F), np.full(p.shape, SIGMA_PHI)
    used = np.asarray(gaps) >= MIN_SHAPE_GAP
    loc = localise(dm, d, p, sd, sp, n_refine=3, level=LEVEL)
    np.testing.assert_array_equal(loc.shapes_used, used)
    assert loc.n_obs == 3 + p.shape[1] * int(used.sum())
    assert mem in loc.group[0] and abs(loc.reduction[0] - 0.5) <= 0.011
    every = localise(dm, d, p, sd, sp, n_refine=3, min_shape_gap=0.0, level=LEVEL)
    assert every.shapes_used.all() and every.n_obs == 3 + p.size


def test_a_mode_the_sensors_do_not_see_is_no_neighbour(tmp_path):
    """A 6.6-m beam free to twist: its first torsional mode (about 122 Hz) lies 7.5 %
    below its sixth bending mode (132 Hz), but vertical sensors on its axis do not see it,
    so mixing with it cannot change the measured shape: it is no neighbour, and that
    mode's shape changes stay in J. The tracked modes are found by their sensor shapes,
    the lowest alike (eleven sensors alias high bending modes onto low ones)."""
    st = _beam(tmp_path, L=6.6, torsion=True)
    model = st.fe_model()
    sensors = np.arange(2, 13)
    fe = modal_analysis(model, n_modes=12, E=st.E, G=st.G, density=st.density)
    z = fe.shape.sel(node=sensors, dof="uz").values
    f = fe.frequency.values
    seen = np.sum(z ** 2, axis=1) > 1e-6
    bend = np.flatnonzero(seen)[3:6]               # bending modes 4, 5, 6
    twist = np.flatnonzero(~seen)[0]
    assert abs(f[twist] / f[bend[2]] - 1) < MIN_SHAPE_GAP
    dm = damage_model(model, sensors, E=st.E, G=st.G, density=st.density,
                      start_shapes=z[bend] / np.linalg.norm(z[bend], axis=1, keepdims=True))
    np.testing.assert_allclose(dm.frequency, f[bend], rtol=1e-9)
    np.testing.assert_allclose(dm.neighbour_gap[2], 1 - f[bend[1]] / f[bend[2]], rtol=1e-9)
    assert dm.neighbour_gap.min() > MIN_SHAPE_GAP
    from trussnb.method.localisation import _predict

    e = np.ones(len(model.ke_el))
    e[2] = 0.6
    m = modal_analysis(model, n_modes=dm.basis.shape[1], E=st.E, G=st.G, density=st.density,
                       e_factors=e)
    d, p = _predict(dm, m.frequency.values, m.shape.sel(node=sensors, dof="uz").values.T)
    loc = localise(dm, d, p, np.full(3, SIGMA_F), np.full(p.shape, SIGMA_PHI), level=LEVEL,
                   n_refine=N_REFINE)
    assert loc.shapes_used.all() and loc.members[0] == 2 and 9 not in loc.group[0]


def test_the_left_out_shapes_do_not_steer_the_result(truss_twin):
    """V2's shape changes (its twin neighbour 1.7 % away) corrupted by a pattern that
    points at another member: with every mode's shapes the corruption moves the result;
    with the rule J ignores it, and the result is that of the clean observations."""
    t, model, dm = truss_twin
    mem, other = t.member_by_index(5), t.member_by_index(11)
    d, p = _observed(dm, model, t.sensor_nodes, mem, 0.5)
    _, p_other = _observed(dm, model, t.sensor_nodes, other, 0.9)
    bad = p.copy()
    bad[1] = 20 * p_other[1]                      # V2's shape change: another member's, ×20
    sd, sp = np.full(3, SIGMA_F), np.full(p.shape, SIGMA_PHI)
    clean = localise(dm, d, p, sd, sp, n_refine=3, level=LEVEL)
    ruled = localise(dm, d, bad, sd, sp, n_refine=3, level=LEVEL)
    every = localise(dm, d, bad, sd, sp, n_refine=3, min_shape_gap=0.0, level=LEVEL)
    assert not ruled.shapes_used[1]
    assert ruled.members[0] == clean.members[0] == mem
    np.testing.assert_allclose(ruled.objective[0], clean.objective[0], atol=1e-9)
    assert every.objective[0] > clean.objective[0] + 100

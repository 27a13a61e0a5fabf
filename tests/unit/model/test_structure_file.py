"""structure.yaml (issue 17, item 1): the SPEC truss as a file, a beam against
Euler–Bernoulli, and every malformed structure named."""
import numpy as np
import pytest

from trussnb.model.fe import FEModel, modal_analysis
from trussnb.model.structure import (BAY_WIDTH, DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS,
                                     build_truss)
from trussnb.model.structure_file import (StructureError, read_structure, spec_structure_path,
                                          write_structure)


def _spec_supports(t):
    sup = {}
    for plane in ("near", "far"):
        sup[t.node("bottom", plane, 0)] = ["ux", "uy", "uz"]
        sup[t.node("bottom", plane, 14)] = ["uy", "uz"]
    return sup


def test_the_spec_truss_file_is_the_truss(tmp_path):
    """The committed file is what write_structure makes of build_truss, and its FE
    model has the truss's modes."""
    t = build_truss()
    fresh = write_structure(t, tmp_path / "spec.yaml", E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                            density=DENSITY, supports=_spec_supports(t),
                            depth_levels=(0.0, BAY_WIDTH))
    assert fresh.read_text() == spec_structure_path().read_text()
    s = read_structure(spec_structure_path())
    a = modal_analysis(s.fe_model(), n_modes=12, E=s.E, G=s.G, density=s.density)
    b = modal_analysis(FEModel.from_truss(t), n_modes=12)
    np.testing.assert_allclose(a.frequency.values, b.frequency.values, rtol=1e-10)
    assert s.depth_levels == (0.0, BAY_WIDTH) and s.axes["vertical"] == "z"


def _beam(tmp_path, n_el=20, L=4.0, supports=None, extra=""):
    nodes = "\n".join(f"  {k + 1}: [{L * k / n_el}, 0.0, 0.0]" for k in range(n_el + 1))
    members = "\n".join(f"  - [{k + 1}, {k + 2}]" for k in range(n_el))
    sup = supports if supports is not None else \
        f"  1: [ux, uy, uz, rx]\n  {n_el + 1}: [uy, uz]"
    p = tmp_path / "beam.yaml"
    p.write_text(f"units: SI\nmaterial: {{E: 2.1e11, G: 8.1e10, density: 7850.0}}\n"
                 f"section: {{outer_diameter: 0.06, inner_diameter: 0.05}}\n"
                 f"nodes:\n{nodes}\nmembers:\n{members}\nsupports:\n{sup}\n{extra}")
    return p


def test_a_simply_supported_beam_has_euler_bernoulli_frequencies(tmp_path):
    s = read_structure(_beam(tmp_path))
    m = modal_analysis(s.fe_model(), n_modes=6, E=s.E, G=s.G, density=s.density)
    A, I = s.section.area, s.section.second_moment
    f1 = (np.pi / 4.0) ** 2 * np.sqrt(s.E * I / (s.density * A)) / (2 * np.pi)
    f = m.frequency.values
    # bending in y and z are equal (a tube): the first two modes are the first bending
    np.testing.assert_allclose(f[:2], f1, rtol=2e-3)
    np.testing.assert_allclose(f[2:4], 4 * f1, rtol=5e-3)


@pytest.mark.parametrize("edit, match", [
    (lambda t: t.replace("  - [1, 2]", "  - [1, 99]"), "names node 99, which does not exist"),
    (lambda t: t.replace("  - [1, 2]", "  - [1, 2]\n  - [2, 1]"), "given twice"),
    (lambda t: t.replace("  - [1, 2]", "  - [1, 1]"), "zero length"),
    (lambda t: t.replace("[ux, uy, uz, rx]", "[ux, uy, uz, spin]"), "unknown DOF 'spin'"),
    (lambda t: t.replace("  - [1, 2]", "  - {nodes: [1, 2], section: big}"), "one section"),
    (lambda t: t.replace("units: SI", "units: imperial"), "units must be SI"),
    (lambda t: t.replace("  3: [", "  33: ["), "without gaps"),
    (lambda t: t + "loads: {}\n", "unknown key"),
])
def test_malformed_structures_are_named(tmp_path, edit, match):
    p = _beam(tmp_path)
    p.write_text(edit(p.read_text()))
    with pytest.raises(StructureError, match=match):
        read_structure(p)


def test_a_mechanism_is_refused_naming_where_it_moves(tmp_path):
    """Without the torsion support the beam spins about its axis freely (rx); without
    the end's uz it is a rigid-body pendulum."""
    with pytest.raises(StructureError, match=r"mechanism.*in rx"):
        read_structure(_beam(tmp_path, supports="  1: [ux, uy, uz]\n  21: [uy, uz]"))
    with pytest.raises(StructureError, match="mechanism"):
        read_structure(_beam(tmp_path, supports="  1: [ux, uy, uz, rx]"))


@pytest.mark.parametrize("edit, match", [
    (lambda t: t.replace("  21: [uy, uz]", "  21:"), "a list of fixed DOFs"),
    (lambda t: t.replace("  - [1, 2]", "  - [1, two]"), "must be integers"),
    (lambda t: t.replace("  21: [uy, uz]", "  21: uz"), "a list of fixed DOFs"),
])
def test_malformed_entries_are_named_not_tracebacks(tmp_path, edit, match):
    p = _beam(tmp_path)
    p.write_text(edit(p.read_text()))
    with pytest.raises(StructureError, match=match):
        read_structure(p)

"""The localisation twin's cross-frame factor (issue 18, item 3;
``trussnb.method.cross_frames``).

The "record" here is the exact eigen solution of the SPEC truss whose cross frames are
stiffer by a known factor (1.6: the field world's truth has its lateral–torsional
neighbour of V2 above V2, the nominal frame model below it). The tuning must recover the
factor from that neighbour's frequency and shape alone, and a localisation on the tuned
twin must find a member's loss where the untuned twin veers.
"""
import numpy as np
import pytest

from trussnb.io.params import schema_defaults
from trussnb.method.cross_frames import cross_frame_factors, tune_cross_frames
from trussnb.method.localisation import _predict, damage_model, localise
from trussnb.method.modal_id import mac
from trussnb.model.fe import FEModel, modal_analysis
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss

TRUE_FACTOR = 1.6

#: The pipeline's interval level (the schema's localisation.level).
LEVEL = schema_defaults()["localisation.level"]


@pytest.fixture(scope="module")
def stiff_frames():
    """The truss with its cross frames 1.6 × stiffer: its modes at the sensors."""
    t = build_truss()
    model = FEModel.from_truss(t)
    e = cross_frame_factors(model, TRUE_FACTOR)
    m = modal_analysis(model, n_modes=16, e_factors=e)
    return t, model, e, m


def _record_view(t, m):
    """What a record shows: V2 (tracked) and the other modes (found), at the sensors."""
    sh = m.shape.sel(node=t.sensor_nodes, dof="uz").values
    sh = sh / np.linalg.norm(sh, axis=1, keepdims=True)
    v2 = int(np.flatnonzero(m.vertical_order.values == 2)[0])
    others = [k for k in range(len(sh)) if m.vertical_order.values[k] == 0]
    return m.frequency.values[v2], sh[v2], m.frequency.values[others], sh[others]


def test_the_factor_is_recovered_from_the_neighbour(stiff_frames):
    t, model, _, m = stiff_frames
    f2, s2, fo, so = _record_view(t, m)
    res = tune_cross_frames(model, t.sensor_nodes, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                            density=DENSITY, tracked_frequency=f2, tracked_shape=s2,
                            found_frequency=fo, found_shapes=so)
    assert abs(res.factor - TRUE_FACTOR) < 0.01, res
    assert res.initial_hz < f2 < res.measured_hz       # the nominal neighbour is below V2
    assert abs(res.twin_hz - res.measured_hz) < 0.01 and res.mac > 0.99


def test_without_a_found_neighbour_the_factor_stays_one(stiff_frames):
    t, model, _, m = stiff_frames
    f2, s2, fo, so = _record_view(t, m)
    far = np.abs(fo / f2 - 1) > 0.3                    # only modes far from V2 were found
    res = tune_cross_frames(model, t.sensor_nodes, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                            density=DENSITY, tracked_frequency=f2, tracked_shape=s2,
                            found_frequency=fo[far], found_shapes=so[far])
    assert res.factor == 1.0 and np.isnan(res.measured_hz)
    assert "no found mode" in res.note


def test_the_damage_model_carries_the_factor(stiff_frames):
    t, model, e, m = stiff_frames
    dm = damage_model(model, t.sensor_nodes, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                      density=DENSITY, e_factors=e)
    vert = m.frequency.values[np.flatnonzero(m.vertical_order.values > 0)[:3]]
    np.testing.assert_allclose(dm.frequency, vert, rtol=1e-9)
    with pytest.raises(ValueError, match="positive factors"):
        damage_model(model, t.sensor_nodes, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                     density=DENSITY, e_factors=np.zeros(len(e)))


def test_the_tuned_twin_localises_where_the_untuned_one_veers(stiff_frames):
    """Member 2 (captured index) at 0.56, as damage09: in the stiff-frame structure V2
    moves away from its neighbour; the untuned twin's V2 veers into its own neighbour
    below it (shape change ≫ the structure's)."""
    t, model, e, _ = stiff_frames
    mem, r = t.member_by_index(2), 0.56
    tuned = damage_model(model, t.sensor_nodes, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                         density=DENSITY, e_factors=e)
    ed = e.copy()
    ed[mem] *= 1 - r
    md = modal_analysis(model, n_modes=tuned.basis.shape[1], e_factors=ed)
    d, p = _predict(tuned, md.frequency.values,
                    md.shape.sel(node=t.sensor_nodes, dof="uz").values.T)
    sd, sp = np.full(3, 0.002), np.full(p.shape, 0.005)
    # every mode's shapes (min_shape_gap 0): this is a test of the cross frames' effect on
    # V2's shape prediction, which the default rule leaves out (V2's neighbour is close)
    loc = localise(tuned, d, p, sd, sp, n_refine=3, min_shape_gap=0.0, level=LEVEL)
    assert loc.shapes_used.all()
    assert mem in loc.group[0] and abs(loc.reduction[0] - r) <= 0.011 and loc.fits
    # the untuned twin: V2's predicted shape change at the true loss is far larger
    untuned = damage_model(model, t.sensor_nodes, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                           density=DENSITY)
    e1 = np.ones(len(e))
    e1[mem] = 1 - r
    mu = modal_analysis(model, n_modes=untuned.basis.shape[1], e_factors=e1)
    _, pu = _predict(untuned, mu.frequency.values,
                     mu.shape.sel(node=t.sensor_nodes, dof="uz").values.T)
    assert np.linalg.norm(pu[1]) > 3 * np.linalg.norm(p[1])
    assert mac(pu[1] + untuned.shapes[1], untuned.shapes[1]) < 0.99

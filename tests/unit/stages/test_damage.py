"""Stage 06b (trussnb.stages.damage): the damage test and the localisation on case folders
written here.

The "identified" modes are exact FE modes of the SPEC truss — undamaged, and with one
captured member's E reduced (full eigen solves) — each with a bootstrap of known
spread, so the stage must detect the change, rank that member first (by its Table 1
number) at its reduction, and report the frequency changes it was given.
"""
import warnings

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.method.localisation import damage_model, exact_changes
from trussnb.model.fe import FEModel
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss
from trussnb.stages.damage import assess_damage, damage_summary, twin_damage_model

INDEX, R = 5, 0.5                        # Table 1 numbering: captured member 5, E × 0.5
SF, SP, B = 0.002, 0.005, 200            # bootstrap spread: 0.2 % in f, 0.005 per shape entry
a = cv.attrs


def _twin_attrs(factor=1.0, cross=None):
    d = {"tuned_E_Pa": factor * YOUNGS_MODULUS, "tuned_G_Pa": factor * SHEAR_MODULUS,
         "tuned_rho": DENSITY}
    if cross is not None:
        d["cross_frame_factor"] = cross
    return d


def _modal_id(folder, f, shapes, seed):
    rng = np.random.default_rng(seed)
    K, P = shapes.shape
    fb = f * (1 + SF * rng.standard_normal((B, K)))
    sb = shapes + SP * rng.standard_normal((B, K, P))
    pts = [f"S{k}" for k in range(1, P + 1)]
    cv.write_dataset(xr.Dataset(
        {"frequency_efdd": (("record", "mode"), f[None], a("Hz", "EFDD")),
         "shape": (("record", "mode", "point"), shapes[None], a("1", "shape")),
         "frequency_boot": (("record", "boot", "mode"), fb[None], a("Hz", "boot")),
         "shape_boot": (("record", "boot", "mode", "point"), sb[None], a("1", "boot"))},
        coords={"record": ("record", ["whole"], a("1", "record")),
                "mode": ("mode", np.arange(1, K + 1), a("1", "mode")),
                "point": ("point", pts, a("1", "point"))},
        attrs={"fs": 120.0}), case_file(folder, "modal_id"))


@pytest.fixture(scope="module")
def nominal():
    t = build_truss()
    dm = damage_model(FEModel.from_truss(t), t.sensor_nodes, E=YOUNGS_MODULUS,
                      G=SHEAR_MODULUS, density=DENSITY)
    return t, dm


@pytest.fixture
def folders(tmp_outputs, nominal):
    t, dm = nominal
    u, d = case_dir("undamaged", "quick"), case_dir("damage01", "quick")
    _modal_id(u, dm.frequency, dm.shapes, seed=1)
    cv.write_dataset(xr.Dataset(coords={"mode": ("mode", [1, 2, 3], a("1", "mode"))},
                                attrs=_twin_attrs()), case_file(u, "twin"))
    delta, dphi = exact_changes(dm, t.member_by_index(INDEX), [R])
    _modal_id(d, dm.frequency * (1 + delta[0]), dm.shapes + dphi[0], seed=2)
    labels = [f"S{k}" for k in range(1, 17)]
    cv.write_dataset(xr.Dataset(coords={"point": ("point", labels, a("1", "point")),
                                        "node": ("point", t.sensor_nodes, a("1", "node"))}),
                     case_file(d, "displacement"))
    return u, d, delta[0]


@pytest.mark.slow
def test_a_known_loss_is_detected_and_localised_to_its_member(folders):
    u, d, delta = folders
    p = load_params("damage01", "quick")
    assert assess_damage(load_params("undamaged", "quick"), u) is None   # the reference case
    ds = assess_damage(p, d)
    assert case_file(d, "damage").exists()
    assert ds.attrs["detected"] == 1 and ds.attrs["p_value"] < 1e-6
    np.testing.assert_allclose(ds.frequency_change.values, delta, atol=1e-12)
    se = np.sqrt(2) * SF                                   # both cases' spreads
    np.testing.assert_allclose(ds.frequency_change_se.values, se, rtol=0.15)
    assert list(ds.tested.values) == [1, 1, 0]             # V3's band reaches 60 Hz
    assert ds.candidate_index.values[0] == INDEX, ds.candidate_index.values[:5]
    assert abs(float(ds.candidate_reduction[0]) - R) <= 0.011
    lo, hi = ds.attrs["reduction_interval"]
    assert lo - 0.011 <= R <= hi + 0.011
    assert ds.attrs["localisable"] == 1 and ds.attrs["single_member_fits"] == 1


def test_without_a_bootstrap_there_is_no_test_and_it_says_so(folders):
    u, d, _ = folders
    m = cv.open_dataset(case_file(d, "modal_id")).drop_vars(["frequency_boot", "shape_boot"])
    m.load()
    cv.write_dataset(m, case_file(d, "modal_id"))
    with pytest.warns(UserWarning, match="no bootstrap"):
        assert assess_damage(load_params("damage01", "quick"), d) is None
    assert not case_file(d, "damage").exists()


def test_the_summary_puts_each_change_in_its_interval_in_percent():
    level = 0.9
    z = 1.6448536269514722                     # the normal's 95 % point: a 90 % interval
    assert stats.norm.ppf(0.5 + level / 2) == pytest.approx(z)
    ds = xr.Dataset(
        {"frequency_change": ("mode", [-0.02, -0.001, 0.0]),
         "frequency_change_se": ("mode", [0.002, 0.003, 0.001]),
         "frequency_p": ("mode", [1e-20, 0.37, 0.5]),
         "mac_deficit": ("mode", [0.01, 0.0, 0.002]), "mac_p": ("mode", [0.1, 0.9, 0.4]),
         "candidate_index": ("rank", [5, 0]), "candidate_member": ("rank", [7, 95]),
         "candidate_reduction": ("rank", [0.5, 0.3]),
         "candidate_objective": ("rank", [0.1, 9.0]),
         "candidate_group": ("rank", ["7", "95 80"])},
        coords={"mode": [1, 2, 3], "rank": [1, 2], "neighbour_gap": ("mode", [0.15, 0.017, 0.07]),
                "shape_used": ("mode", np.array([1, 0, 0], np.int8))},
        attrs={"level": level})
    modes, cand = damage_summary(ds)
    np.testing.assert_allclose(modes["change [%]"], [-2.0, -0.1, 0.0])
    np.testing.assert_allclose(modes["CI low [%]"], [-2 - 0.2 * z, -0.1 - 0.3 * z, -0.1 * z])
    np.testing.assert_allclose(modes["CI high [%]"], [-2 + 0.2 * z, -0.1 + 0.3 * z, 0.1 * z])
    np.testing.assert_allclose(modes["twin's nearest mode [%]"], [15.0, 1.7, 7.0])
    assert list(modes["shape changes localise"]) == [True, False, False]
    assert list(cand.index) == [1, 2] and list(cand["member (Table 1; 0: none)"]) == [5, 0]
    assert list(cand["cannot tell from"]) == ["7", "95 80"]


def test_the_twin_for_localisation_is_the_tuned_one_and_built_once(nominal):
    """E and G both × 1.1 scale the stiffness by 1.1: every frequency by √1.1; the cross
    frames' factor of stage 06 is carried as the members' E factors."""
    from trussnb.method.cross_frames import cross_frame_factors

    t, dm0 = nominal
    twin = xr.Dataset(attrs=_twin_attrs(1.1))
    dm = twin_damage_model(twin, t.sensor_nodes)
    assert twin_damage_model(twin, t.sensor_nodes) is dm               # one per session
    np.testing.assert_allclose(dm.frequency, np.sqrt(1.1) * dm0.frequency, rtol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(dm.shapes * dm0.shapes, axis=1)), 1, atol=1e-9)
    framed = twin_damage_model(xr.Dataset(attrs=_twin_attrs(1.0, cross=1.3)), t.sensor_nodes)
    np.testing.assert_array_equal(framed.e_factors, cross_frame_factors(dm0.model, 1.3))
    assert np.sum(framed.e_factors != 1) > 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert twin_damage_model(xr.Dataset(attrs=_twin_attrs(1.0, cross=1.0)),
                                 t.sensor_nodes).e_factors.tolist() == [1.0] * len(t.members)

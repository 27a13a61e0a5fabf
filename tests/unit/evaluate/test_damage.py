"""The damage evaluation (trussnb.evaluate.damage): stage 06b's results against the damage
each case was made with, on datasets written here. The cases' damage is Table 1's, typed
again (tests/unit/io/test_params.py): damage01 member 3 at 0.527, damage02 member 18 at
0.527."""
import numpy as np
import xarray as xr

from trussnb.evaluate.damage import damage_table, true_rank
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.paths import case_dir
from trussnb.model.structure import build_truss

a = cv.attrs
F_U = np.array([8.27, 27.23, 57.44])                  # the undamaged FE frequencies [Hz]
Z90 = 1.6448536269514722                              # a 90 % interval's half-width in SE


def _table4(case, f):
    cv.write_dataset(xr.Dataset(
        {"fe_frequency": (("record", "mode"), np.asarray(f)[None], a("Hz", "FE exact"))},
        coords={"record": ("record", ["whole"], a("1", "r")),
                "mode": ("mode", [1, 2, 3], a("1", "m"))}),
        case_file(case_dir(case, "quick"), "table4"))


def _damage(case, change, se, groups, index, reduction=0.5, detected=1):
    n = len(groups)
    cv.write_dataset(xr.Dataset(
        {"frequency_change": ("mode", change, a("1", "change")),
         "frequency_change_se": ("mode", se, a("1", "se")),
         "candidate_index": ("rank", index, a("1", "Table 1")),
         "candidate_reduction": ("rank", np.full(n, reduction), a("1", "r")),
         "candidate_group": ("rank", groups, a("1", "group"))},
        coords={"mode": ("mode", [1, 2, 3], a("1", "m")),
                "rank": ("rank", np.arange(1, n + 1), a("1", "rank"))},
        attrs={"level": 0.9, "detected": detected, "p_value": 1e-4 if detected else 0.4,
               "reduction_interval": [0.48, 0.55]}), case_file(case_dir(case, "quick"), "damage"))


def test_true_rank_is_the_first_group_holding_the_member():
    ds = xr.Dataset({"candidate_group": ("rank", ["7", "3 12", "12 40"])},
                    coords={"rank": [1, 2, 3]})
    assert [true_rank(ds, m) for m in (7, 3, 12, 40, 99)] == [1, 2, 2, 3, None]


def test_each_damaged_case_is_scored_against_its_table1_damage(tmp_outputs):
    t = build_truss()
    m3, m18 = t.member_by_index(3), t.member_by_index(18)
    _table4("undamaged", F_U)
    f1 = F_U * np.array([0.98, 0.995, 0.99])
    _table4("damage01", f1)
    change, se = np.array([-0.019, -0.006, -0.012]), np.array([0.002, 0.004, 0.003])
    _damage("damage01", change, se, [f"{m18}", f"{m3} {m18 + 1}"], [18, 3])
    _table4("damage02", F_U * 0.99)
    _damage("damage02", [-0.01] * 3, [0.002] * 3, ["1", "2"], [1, 2], detected=0)
    table = damage_table("quick", ["undamaged", "damage01", "damage02", "damage03"])
    assert list(table.index) == [(c, k) for c in ("damage01", "damage02") for k in (1, 2, 3)]
    one = table.loc["damage01"]
    assert list(one["member"]) == [3] * 3 and list(one["reduction"]) == [0.527] * 3
    np.testing.assert_allclose(one["true shift [%]"], [-2.0, -0.5, -1.0], atol=1e-9)
    np.testing.assert_allclose(one["true / SE"], [0.02 / 0.002, 0.005 / 0.004, 0.01 / 0.003])
    np.testing.assert_allclose(one["measured [%]"], 100 * change)
    np.testing.assert_allclose(one["CI low [%]"], 100 * (change - Z90 * se))
    np.testing.assert_allclose(one["CI high [%]"], 100 * (change + Z90 * se))
    assert list(one["true member's rank"]) == [2] * 3       # member 3 is in rank 2's group
    assert list(one["top 3 (Table 1 members)"]) == ["18, 3"] * 3
    assert one["detected"].all() and one["reduction interval"].iloc[0] == (0.48, 0.55)
    two = table.loc["damage02"]
    assert list(two["true member's rank"]) == ["not in the top 2"] * 3   # member 18 absent
    assert not two["detected"].any()


def test_without_the_reference_cases_table4_there_is_no_table(tmp_outputs):
    _table4("damage01", F_U)
    _damage("damage01", [-0.01] * 3, [0.002] * 3, ["1"], [1])
    assert damage_table("quick", ["damage01"]).empty

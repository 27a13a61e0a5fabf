"""Damage detection and localisation against the cases' known damage (evaluation).

Reads what stage 06b wrote (``damage``) and, after the fact, the damage each synthetic
case was made with (Table 1: its member and reduction) and the FE exact frequencies of
the as-built damaged and undamaged models (``table4``): the true shift of every mode,
whether the test detected the case, and where the true member ranks among the
candidates (its group: the members the data cannot tell from it).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats

from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.stages.table import REFERENCE_CASE

__all__ = ["true_rank", "damage_table"]


def true_rank(ds, member: int) -> int | None:
    """The first rank whose group holds the FE member ``member`` (None: not among the
    candidates).

    Parameters
    ----------
    ds : xarray.Dataset
        A ``damage`` dataset (``rank``, ``candidate_group``: space-separated members).
    member : int
        The FE member (position into the truss's members).

    Returns
    -------
    int or None
        The rank, or None.
    """
    for r, g in zip(ds["rank"].values, ds.candidate_group.values):
        if member in {int(x) for x in str(g).split()}:
            return int(r)
    return None


def damage_table(profile: str, cases: Sequence[str] | None = None, *,
                 world: str = "paper") -> pd.DataFrame:
    """Per damaged case: the true member and reduction, per vertical mode the true
    (FE exact) shift and the measured one with its interval, detected or not, and the
    rank of the true member's group with the top three candidates.

    Parameters
    ----------
    profile : str
        The profile whose results are read.
    cases : sequence of str, optional
        The cases (default: Table 1's); the reference case and those without a
        ``damage`` dataset are left out.
    world : str, optional
        The world.

    Returns
    -------
    pandas.DataFrame
        One row per (case, mode); empty if the reference case has no ``table4``.
    """
    from trussnb.io.params import CASES
    from trussnb.model.structure import build_truss

    truss = build_truss()
    ref4 = case_file(case_dir(REFERENCE_CASE, profile, world), "table4")
    if not ref4.exists():
        return pd.DataFrame()
    f_u = cv.open_dataset(ref4).isel(record=-1).fe_frequency.values
    rows = {}
    for c in (cases or CASES):
        folder = case_dir(c, profile, world)
        if c == REFERENCE_CASE or not case_file(folder, "damage").exists():
            continue
        ds = cv.open_dataset(case_file(folder, "damage"))
        t4 = cv.open_dataset(case_file(folder, "table4")).isel(record=-1)
        p = load_params(c, profile, world=world)
        idx, red = int(p["damage.member"]), float(p["damage.reduction"])
        pos = truss.member_by_index(idx)
        rank = true_rank(ds, pos)
        z = stats.norm.ppf(0.5 + ds.attrs["level"] / 2)
        true = t4.fe_frequency.values / f_u - 1
        top = ", ".join(str(int(i)) for i in ds.candidate_index.values[:3])
        for k in range(ds.sizes["mode"]):
            d, se = float(ds.frequency_change[k]), float(ds.frequency_change_se[k])
            rows[(c, k + 1)] = {
                "member": idx, "reduction": red, "true shift [%]": 100 * true[k],
                "true / SE": abs(true[k]) / se,
                "measured [%]": 100 * d, "CI low [%]": 100 * (d - z * se),
                "CI high [%]": 100 * (d + z * se),
                "detected": bool(ds.attrs["detected"]), "p": float(ds.attrs["p_value"]),
                "true member's rank": (rank if rank is not None
                                       else f"not in the top {ds.sizes['rank']}"),
                "top 3 (Table 1 members)": top,
                "estimated reduction": float(ds.candidate_reduction[0]),
                "reduction interval": tuple(np.round(ds.attrs["reduction_interval"], 2))}
    t = pd.DataFrame.from_dict(rows, orient="index")
    if len(t):
        t.index = pd.MultiIndex.from_tuples(t.index, names=["case", "mode"])
    return t

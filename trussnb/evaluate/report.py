"""Results of every case, gathered along a ``case`` dimension (notebook 07).

Each function reads the datasets the case notebooks saved — nothing is
recomputed — and combines them with :func:`combine`, which puts the damaged
member and its stiffness reduction (Table 1) as coordinates on ``case``.
The ``*_table`` functions give pandas tables with the paper's numbers
(:mod:`trussnb.evaluate.paper`) beside ours where the paper prints them.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.evaluate import paper
from trussnb.io.params import CASES, load_params
from trussnb.io.case import case_file
from trussnb.io.paths import case_dir
from trussnb.stages.table import REFERENCE_CASE

__all__ = ["case_status", "available_cases", "combine", "table2", "table3", "table3_table",
           "floor_table", "for_display",
           "table3_worlds", "table4", "table4_table", "camera_interval", "modal_targets",
           "table5_table",
           "correlation", "damaged_twins", "seed_note", "stored_seeds"]


#: Table 3's column names for the ``displacement`` dataset's conversions (the paper's six,
#: then trussnb's modal expansion).
METHOD_LABELS = {"tutorial_HA_TR": "HA/TR", "OPTME_TR": "OPTME/TR", "OPTME_INV": "OPTME/INV",
                 "HA_OPTTR": "HA/OPTTR", "OPTME_OPTTR": "OPTME/OPTTR", "proposed": "proposed",
                 "OPTME_MX": "OPTME/MX"}


def case_status(shown: Sequence[str], by_hand: Sequence[str] = (),
                left_out: dict | None = None) -> pd.DataFrame:
    """Every Table 1 case and whether the report shows it (and why not).

    ``shown``, ``by_hand`` and ``left_out`` are those of
    :func:`trussnb.run.batch.report_inputs`.

    Parameters
    ----------
    shown : sequence of str
        The cases the report shows.
    by_hand : sequence of str, optional
        Those of them run by hand (no batch stamp).
    left_out : dict, optional
        Case -> why it is left out (default reason: "no results").

    Returns
    -------
    pandas.DataFrame
        One row per Table 1 case, column "in this report".
    """
    left_out = dict(left_out or {})
    rows = []
    for c in CASES:
        if c in shown:
            rows.append("shown" + (" (run by hand: no batch stamp), marked *" if c in by_hand
                                   else ""))
        else:
            rows.append("left out: " + left_out.get(c, "no results"))
    return pd.DataFrame({"in this report": rows}, index=pd.Index(list(CASES), name="case"))


def available_cases(profile: str, key: str, cases: Sequence[str] | None = None, *, world: str = "paper") -> list[str]:
    """The cases (in Table 1 order) whose folder has dataset ``key``
    (a key of :data:`trussnb.io.case.FILES`).

    Parameters
    ----------
    profile : str
        The profile.
    key : str
        The dataset.
    cases : sequence of str, optional
        The cases to look at (default: Table 1's; ``[]``: none).
    world : str, optional
        The world.

    Returns
    -------
    list of str
        Those of ``cases`` whose dataset exists, in their order.
    """
    cases = CASES if cases is None else cases  # [] means none, not all
    return [c for c in cases if case_file(case_dir(c, profile, world), key).exists()]


def combine(profile: str, key: str, cases: Sequence[str] | None = None, *, world: str = "paper") -> xr.Dataset:
    """Dataset ``key`` of every case that has it, concatenated along ``case``.

    Raises FileNotFoundError if no case has it (names the dataset and profile).

    Parameters
    ----------
    profile, key : str
        The profile and the dataset (a key of :data:`trussnb.io.case.FILES`).
    cases : sequence of str, optional
        The cases (default: Table 1's).
    world : str, optional
        The world.

    Returns
    -------
    xarray.Dataset
        The cases' datasets along ``case`` (attributes dropped), with the
        coordinates ``damage_member`` and ``damage_reduction`` of each case's
        parameters.
    """
    found = available_cases(profile, key, cases, world=world)
    if not found:
        raise FileNotFoundError(f"no case of profile {profile!r} has {key} yet: run the batch "
                                f"(python -m trussnb batch --profile {profile})")
    parts = [cv.open_dataset(case_file(case_dir(c, profile, world), key)) for c in found]
    for p in parts:
        p.attrs = {}
    params = [load_params(c, profile, world=world) for c in found]
    out = xr.concat(parts, dim="case", coords="minimal", compat="override",
                    combine_attrs="drop")
    return out.assign_coords(
        case=("case", found, cv.attrs("1", "case (Table 1)")),
        damage_member=("case", [p["damage.member"] for p in params],
                       cv.attrs("1", "damaged member index (0: none)")),
        damage_reduction=("case", [p["damage.reduction"] for p in params],
                          cv.attrs("1", "fractional reduction of that member's E")))


def table2(profile: str, *, world: str = "paper") -> pd.DataFrame:
    """Table 2: initial and optimised geometry, N_int and error; the paper's beside.

    One row per source, one column per quantity (each with its own dtype and
    unit), at the paper's precision: bays to 0.1 mm, N_int a count, the
    error std in 1e-4 m to four decimals.

    Parameters
    ----------
    profile : str
        The profile (the reference case's ``geometry_optimisation`` is read).
    world : str, optional
        The world.

    Returns
    -------
    pandas.DataFrame
        Rows "ours, initial", "ours, optimised", "paper, initial", "paper, optimised".
    """
    g = cv.open_dataset(case_file(case_dir(REFERENCE_CASE, profile, world), "geometry_optimisation"))
    bays = ["longitudinal [m]", "lateral [m]", "vertical [m]"]
    rows = {
        "ours, initial": (*g.bay_initial.values, 2, float(g.error_initial)),
        "ours, optimised": (*g.bay_optimised.values, int(g.n_int), float(g.error_optimised)),
        **{f"paper, {w}": (*(paper.TABLE2[w][b] for b in bays),
                           paper.TABLE2[w]["depth interpolation points"],
                           paper.TABLE2[w]["error std [m]"]) for w in ("initial", "optimised")}}
    t = pd.DataFrame.from_dict(rows, orient="index",
                               columns=[*bays, "depth interpolation points", "error std [m]"])
    t["depth interpolation points"] = t["depth interpolation points"].astype(int)
    t[bays] = t[bays].round(4)
    t.insert(4, "error std [1e-4 m]", (1e4 * t.pop("error std [m]")).round(4))
    return t


def table3(profile: str, cases: Sequence[str] | None = None, *, world: str = "paper") -> xr.Dataset:
    """Table 3 of every case (``table3``, written by notebook 04) along ``case``.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases (default: Table 1's).
    world : str, optional
        The world.

    Returns
    -------
    xarray.Dataset
        :func:`combine` of ``table3``.
    """
    return combine(profile, "table3", cases, world=world)


def table3_table(profile: str, cases: Sequence[str] | None = None, *, world: str = "paper") -> pd.DataFrame:
    """Table 3 [1e-4 m], ours and (where printed) the paper's, with the means.

    Columns are (method, "ours"|"paper"); the "mean" row averages the cases
    shown (in the "paper" columns, the paper's printed rows of those cases).

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases (default: Table 1's, those with results).
    world : str, optional
        The world.

    Returns
    -------
    pandas.DataFrame
        One row per case and "mean"; NaN where the paper has no value.
    """
    t3 = table3(profile, cases, world=world)
    ours = (1e4 * t3.error_std).to_pandas()
    ours.columns = [METHOD_LABELS.get(str(m), str(m)) for m in ours.columns]
    labels = list(ours.columns)
    pap = pd.DataFrame({c: paper.TABLE3.get(c, (np.nan,) * 6) for c in ours.index},
                       index=list(paper.TABLE3_METHODS)).T
    pap = pap.reindex(columns=labels)  # NaN for methods the paper does not have
    out = pd.concat({"ours": ours, "paper": pap}, axis=1).swaplevel(axis=1)
    out = out[[(m, w) for m in labels for w in ("ours", "paper")]]
    out.loc["mean"] = out.mean()
    return out


def floor_table(profile: str, cases: Sequence[str] | None = None, *, world: str = "paper"
                ) -> pd.DataFrame:
    """Table 3 against the tracking-noise floor, per case and on average.

    Per case: the measured tracking error at the sensors [px], the metres
    per pixel there [mm/px], their floor [1e-4 m] (what no conversion of one
    point can beat, :func:`trussnb.evaluate.truth.conversion_floor`) and each
    conversion's error over it (INV, the proposed method, OPTME/MX, …). A
    ratio near 1 says only better tracking can help; the modal expansion
    combines points and can go below 1. Cases whose ``table3`` was written
    before the floor was stored are left out.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases (default: Table 1's, those with results).
    world : str, optional
        The world.

    Returns
    -------
    pandas.DataFrame
        One row per case and "mean"; empty if no ``table3`` stores the floor.
    """
    t3 = table3(profile, cases, world=world)
    if "floor" not in t3:
        return pd.DataFrame()
    ok = np.isfinite(t3.floor.values)
    t3 = t3.isel(case=np.flatnonzero(ok))
    out = pd.DataFrame({
        "tracking error [px]": t3.tracking_error_px.mean(("point", "axis")).values,
        "metres per pixel [mm/px]": 1e3 * t3.metres_per_pixel.mean("point").values,
        "floor [1e-4 m]": 1e4 * t3.floor.values}, index=pd.Index(t3.case.values, name="case"))
    for m in t3.conversion.values:
        out[f"{METHOD_LABELS.get(str(m), str(m))} / floor"] = t3.floor_ratio.sel(
            conversion=m).values
    out.loc["mean"] = out.mean()
    return out


def for_display(table: pd.DataFrame, decimals: int = 3) -> pd.DataFrame:
    """A report table rounded for the eye, the paper's empty cells shown as "—".

    The paper prints some cases and methods only; its columns (those whose name
    holds "paper") are NaN elsewhere, which reads as a failure. Numbers stay
    numbers in the other columns.

    Parameters
    ----------
    table : pandas.DataFrame
        A table of this module (flat or (method, source) columns).
    decimals : int, optional
        Decimals kept.

    Returns
    -------
    pandas.DataFrame
    """
    out = table.round(decimals)

    def is_paper(c):
        return "paper" in (" ".join(map(str, c)) if isinstance(c, tuple) else str(c))
    for c in [c for c in out.columns if is_paper(c)]:
        out[c] = out[c].astype(object).where(out[c].notna(), "—")
    return out


def table3_worlds(profile: str, worlds: Sequence[str] = ("paper", "field")) -> pd.DataFrame:
    """Table 3's headline per world, side by side [1e-4 m].

    Rows: the worlds with results in ``profile``; columns: the cases shown,
    the mean error of un-optimised INV (OPTME/INV), of the proposed method and
    of OPTME/MX, and the proposed method's cut against INV [%], with the
    paper's own cut beside it. Empty if fewer than two worlds have results.

    Parameters
    ----------
    profile : str
        The profile.
    worlds : sequence of str, optional
        The worlds compared.

    Returns
    -------
    pandas.DataFrame
        One row per world with results (columns as above, and the seed range).
    """
    rows = {}
    for w in worlds:
        found = available_cases(profile, "table3", world=w)
        if not found:
            continue
        m = table3_table(profile, found, world=w).loc["mean"]
        inv, prop = m[("OPTME/INV", "ours")], m[("proposed", "ours")]
        rows[w] = {"cases": len(found), "seeds": _seed_range(profile, found, w),
                   "INV": inv, "proposed": prop, "OPTME/MX": m.get(("OPTME/MX", "ours"), np.nan),
                   "cut [%]": 100 * (1 - prop / inv),
                   "paper cut [%]": 100 * (1 - m[("proposed", "paper")] / m[("OPTME/INV", "paper")])}
    return pd.DataFrame(rows).T if len(rows) > 1 else pd.DataFrame()


def stored_seeds(profile: str, case: str, *, world: str = "paper") -> tuple[str, int | None]:
    """The seed role and the run seed a case's shown results were made with.

    Read from the case's stored settings (``table3``, else ``displacement``),
    not from the parameter files: what ran, not what would run now.

    Parameters
    ----------
    profile, case : str
        The profile and the case.
    world : str, optional
        The world.

    Returns
    -------
    role : str
        "report", "tune", "none" (no results) or, for results made before
        the tune/report split, "tune (made before the seed split)".
    seed : int or None
        The seed the run drew from (``seeds.run_seed``), if stored.
    """
    folder = case_dir(case, profile, world)
    for key in ("table3", "displacement"):
        f = case_file(folder, key)
        if f.exists():
            st = cv.settings_of(cv.open_dataset(f)).get("seeds")
            if st is not None:
                seed = st.get("run_seed")
                return (str(st.get("role", "tune (made before the seed split)")),
                        None if seed is None else int(seed))
    return "none", None


def _seed_range(profile: str, cases: Sequence[str], world: str) -> str:
    got = [stored_seeds(profile, c, world=world) for c in cases]
    roles = sorted({r for r, _ in got})
    seeds = sorted(s for _, s in got if s is not None)
    span = (f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])) if seeds else "?"
    return f"{'/'.join(roles)} {span}"


def seed_note(profile: str, cases: Sequence[str], *, world: str = "paper") -> str:
    """Which seeds the shown results were made with, and of which role (tune or report).

    Read from each case's stored settings (:func:`stored_seeds`), not from
    the parameter files: what was run, not what would run now. The note
    says what the role means for the numbers shown: report seeds are the
    ones no choice was made on; tune seeds are the ones choices were made
    on, so their numbers are not for reporting.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str
        The cases shown.
    world : str, optional
        The world.

    Returns
    -------
    str
        One sentence: the roles and the seed range of the cases with results
        ("seeds: no results" if none has any).
    """
    got = {c: stored_seeds(profile, c, world=world) for c in cases}
    got = {c: rs for c, rs in got.items() if rs[0] != "none"}
    if not got:
        return "seeds: no results"
    roles = sorted({r for r, _ in got.values()})
    seeds = [s for _, s in got.values() if s is not None]
    span = (f" {min(seeds)}-{max(seeds)}" if len(set(seeds)) > 1 else f" {seeds[0]}"
            if seeds else "")
    n = f"{len(got)} case(s)"
    if roles == ["report"]:
        return (f"seeds shown: report{span} ({n}); every choice made by looking at the truth "
                f"was made on tune seeds, never on these")
    if all(r.startswith("tune") for r in roles):
        return (f"seeds shown: {', '.join(roles)}{span} ({n}): the seeds the choices were made "
                f"on — these numbers are for choosing, not for reporting")
    mixed = ", ".join(f"{c}: {r}" for c, (r, _) in got.items())
    return (f"seeds shown: mixed roles{span} ({n}: {mixed}): rerun the tune cases on report "
            f"seeds before reporting these numbers")


def table4(profile: str, cases: Sequence[str] | None = None, *, world: str = "paper") -> xr.Dataset:
    """Table 4 of every case (``table4``, written by notebook 05) along ``case``.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases (default: Table 1's).
    world : str, optional
        The world.

    Returns
    -------
    xarray.Dataset
        :func:`combine` of ``table4``.
    """
    return combine(profile, "table4", cases, world=world)


def table4_table(profile: str, cases: Sequence[str] | None = None,
                 record: str | None = None, *, world: str = "paper") -> pd.DataFrame:
    """Table 4: per case and vertical mode, the exact frequency, truth and
    camera (FDD and EFDD) and the MAC, beside the paper's (exact, ID, MAC).

    "FE exact" is the truth's own model (the OpenSeesPy model in the field
    world, :func:`trussnb.evaluate.truth.truth_vertical_modes`); "nominal FE"
    is trussnb's FE model as built, the one the pipeline's models come from
    (the same model in the paper world).

    ``record``: "first_1200" (the paper's) when present, else the whole record.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases (default: Table 1's, those with results).
    record : str, optional
        The record (as above by default).
    world : str, optional
        The world.

    Returns
    -------
    pandas.DataFrame
        One row per (case, mode), with the camera's bootstrap interval; the record
        in ``attrs["record"]``.
    """
    t4 = table4(profile, cases, world=world)
    if record is None:
        record = "first_1200" if "first_1200" in t4.record.values else str(t4.record.values[-1])
    w = t4.sel(record=record)
    rows = {}
    for c in w.case.values:
        r = w.sel(case=c)
        lo, hi = camera_interval(profile, str(c), record, world=world)
        for k, m in enumerate(r.mode.values):
            p = paper.TABLE4.get(str(c))
            rows[(str(c), int(m))] = {
                "camera CI low [Hz]": lo[k], "camera CI high [Hz]": hi[k],
                "CI covers FE": bool(lo[k] <= float(r.fe_frequency[k]) <= hi[k]),
                "FE exact [Hz]": float(r.fe_frequency[k]),
                "nominal FE [Hz]": (float(r.nominal_fe_frequency[k])
                                    if "nominal_fe_frequency" in r else np.nan),
                "truth FDD [Hz]": float(r.truth_frequency_fdd[k]),
                "camera FDD [Hz]": float(r.camera_frequency_fdd[k]),
                "truth EFDD [Hz]": float(r.truth_frequency_efdd[k]),
                "camera EFDD [Hz]": float(r.camera_frequency_efdd[k]),
                "MAC": float(r.mac[k]),
                "same bin": bool(r.same_fdd_bin[k]),
                "EFDD diff [%]": 100 * float(r.efdd_difference[k]),
                "paper exact [Hz]": p[k][0] if p else np.nan,
                "paper ID [Hz]": p[k][1] if p else np.nan,
                "paper MAC": p[k][2] if p else np.nan}
    t = pd.DataFrame.from_dict(rows, orient="index")
    t.index = pd.MultiIndex.from_tuples(t.index, names=["case", "mode"])
    # the paper prints two decimals; ours get one more (EFDD refines below the line)
    t = t.round({c: 3 for c in t.columns if c.endswith("[Hz]") or "MAC" in c or "%" in c})
    t.attrs["record"] = record
    return t


def camera_interval(profile: str, case: str, record: str, *, world: str = "paper"
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The camera's EFDD frequency interval per vertical mode (``modal_id``'s bootstrap,
    :mod:`trussnb.method.uncertainty`) of one case and record; NaN without one.

    Parameters
    ----------
    profile, case : str
        The profile and the case.
    record : str
        The record of ``modal_id``.
    world : str, optional
        The world.

    Returns
    -------
    low, high : ndarray, shape (n_modes,)
        The interval's ends [Hz] (three NaN without a ``modal_id``).
    """
    path = case_file(case_dir(case, profile, world), "modal_id")
    if not path.exists():
        return np.full(3, np.nan), np.full(3, np.nan)
    m = cv.open_dataset(path)
    if "frequency_ci_low" not in m or record not in m.record.values:
        n = m.sizes["mode"]
        return np.full(n, np.nan), np.full(n, np.nan)
    r = m.sel(record=record)
    return r.frequency_ci_low.values, r.frequency_ci_high.values


def modal_targets(profile: str, cases: Sequence[str] | None = None,
                  key: str = "table4", *, world: str = "paper") -> pd.DataFrame:
    """The modal-fidelity targets, counted over cases and records per mode:
    camera and truth in the same FDD bin, EFDD within 0.1 % of each other,
    MAC at least 0.99 (and the number of case-records). ``key``:
    "table4" (the proposed conversion) or "table4_mx" (OPTME/MX).

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases (default: Table 1's).
    key : str, optional
        The dataset.
    world : str, optional
        The world.

    Returns
    -------
    pandas.DataFrame
        One row per vertical mode (``V1`` …) and "all", the counts as columns.
    """
    t4 = combine(profile, key, cases, world=world)
    rows = {}
    for k, m in enumerate(t4.mode.values):
        w = t4.isel(mode=k)
        rows[f"V{int(m)}"] = {
            "case-records": int(w.mac.size),
            "same FDD bin": int((w.camera_frequency_fdd == w.truth_frequency_fdd).sum()),
            "EFDD within 0.1 %": int((abs(w.camera_frequency_efdd / w.truth_frequency_efdd - 1)
                                      <= 1e-3).sum()),
            "MAC >= 0.99": int((w.mac >= 0.99).sum())}
    t = pd.DataFrame(rows).T
    t.loc["all"] = t.sum()
    return t


def table5_table(profile: str, *, world: str = "paper") -> pd.DataFrame:
    """Table 5: the twin's properties and frequencies before and after tuning.

    Parameters
    ----------
    profile : str
        The profile (the reference case's ``twin`` is read).
    world : str, optional
        The world.

    Returns
    -------
    pandas.DataFrame
        Rows E [GPa], G [GPa], ρ [kg/m³], the three frequencies [Hz] and MACs;
        columns initial, tuned, experiment and the paper's; ``attrs`` the ties and
        the E/ρ and G/E factors.
    """
    from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS

    tw = cv.open_dataset(case_file(case_dir(REFERENCE_CASE, profile, world), "twin"))
    a = tw.attrs
    rows = {
        "E [GPa]": (YOUNGS_MODULUS / 1e9, a["tuned_E_Pa"] / 1e9),
        "G [GPa]": (SHEAR_MODULUS / 1e9, a["tuned_G_Pa"] / 1e9),
        "rho [kg/m3]": (DENSITY, a["tuned_rho"]),
        **{f"f{k + 1} [Hz]": (float(tw.initial_frequency[k]), float(tw.tuned_frequency[k]))
           for k in range(3)},
        **{f"MAC {k + 1}": (float(tw.initial_mac[k]), float(tw.tuned_mac[k])) for k in range(3)},
    }
    t = pd.DataFrame(rows, index=["initial", "tuned"]).T
    t["experiment"] = [np.nan] * 3 + list(tw.experiment_frequency.values) + [np.nan] * 3
    t["paper initial"] = [paper.TABLE5.get(k, (np.nan, np.nan))[0] for k in t.index]
    t["paper tuned"] = [paper.TABLE5.get(k, (np.nan, np.nan))[1] for k in t.index]
    t.attrs.update(n_ties=a["n_ties"], E_over_rho=a["E_over_rho_factor"],
                   G_over_E=a["G_over_E_factor"])
    return t.round(4)  # the paper's Table 5 prints frequencies to four decimals


def correlation(profile: str, cases: Sequence[str] | None = None, *, world: str = "paper") -> xr.DataArray:
    """Eq. 12 per case and sensor (Fig. 9), from ``table4``.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases (default: Table 1's).
    world : str, optional
        The world.

    Returns
    -------
    xarray.DataArray
        ``table4``'s ``correlation`` along ``case``.
    """
    return table4(profile, cases, world=world).correlation


def damaged_twins(profile: str, cases: Sequence[str] | None = None, *, world: str = "paper") -> pd.DataFrame:
    """Fig. 11's numbers: per damaged case and mode, the truth's and the
    camera's identified frequency (EFDD, whole record) and the damaged twin's.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases (default: Table 1's, those with ``twin_damaged`` and ``table4``).
    world : str, optional
        The world.

    Returns
    -------
    pandas.DataFrame
        One row per (case, mode) [Hz], with the camera's interval and the FE exact
        frequency.
    """
    found = [c for c in available_cases(profile, "twin_damaged", cases, world=world)
             if case_file(case_dir(c, profile, world), "table4").exists()]
    rows = {}
    for c in found:
        t4 = cv.open_dataset(case_file(case_dir(c, profile, world), "table4")).isel(record=-1)
        tw = cv.open_dataset(case_file(case_dir(c, profile, world), "twin_damaged"))
        lo, hi = camera_interval(profile, c, str(t4.record.values), world=world)
        for k, m in enumerate(t4.mode.values):
            rows[(c, int(m))] = {"truth EFDD [Hz]": float(t4.truth_frequency_efdd[k]),
                                 "camera EFDD [Hz]": float(t4.camera_frequency_efdd[k]),
                                 "camera CI low [Hz]": lo[k], "camera CI high [Hz]": hi[k],
                                 "damaged twin [Hz]": float(tw.frequency[k]),
                                 "FE exact [Hz]": float(t4.fe_frequency[k])}
    t = pd.DataFrame(rows).T
    if len(t):
        t.index.names = ["case", "mode"]
    return t

"""The report of user cases (notebook ``07_user_report``): measured results alone.

A user case has no truth, so nothing here is an error against one: what each case
measured (its found modes, the conversion its displacements came from and why),
what its twin was tuned to, and how a later visit's modes moved from its baseline
visit's. Everything is read from the datasets stages 04–06 saved; nothing is
recomputed.
"""
from __future__ import annotations

from typing import Sequence

import pandas as pd
import xarray as xr

from trussnb.io.case import case_file
from trussnb.io.conventions import open_dataset
from trussnb.io.paths import case_dir
from trussnb.stages.table import USER_WORLD

__all__ = ["found_modes_table", "user_cases_with_results", "user_summary", "user_modes",
           "user_changes"]


def found_modes_table(modal: xr.Dataset) -> pd.DataFrame:
    """A user case's found modes (the whole record): FDD and EFDD frequency [Hz], EFDD
    damping [%], the singular value each was picked on, with ``modal.method: ssi``
    SSI-cov's frequency [Hz], damping [%] and MPC (NaN where EFDD or SSI has no
    estimate) and, with a structure file, the FE mode each is paired with, its
    frequency [Hz] and their MAC.

    Parameters
    ----------
    modal : xarray.Dataset
        The case's ``modal_id`` (stage 05).

    Returns
    -------
    pandas.DataFrame
        One row per found mode.
    """
    r = modal.isel(record=-1)
    cols = {"FDD [Hz]": r.frequency_fdd.values, "EFDD [Hz]": r.frequency_efdd.values,
            "damping [%]": 100 * r.damping_efdd.values,
            "singular value": r.singular_index.values + 1}
    if "frequency_ssi" in r:          # modal.method: ssi
        cols.update({"SSI [Hz]": r.frequency_ssi.values,
                     "SSI damping [%]": 100 * r.damping_ssi.values,
                     "MPC": r.mpc_ssi.values})
    if "fe_mode" in r:
        cols.update({"FE mode": r.fe_mode.values, "FE [Hz]": r.fe_frequency.values,
                     "MAC with FE": r.mac_prior.values})
    return pd.DataFrame(cols, index=pd.Index(r.mode.values, name="mode"))


def _open(case: str, profile: str, key: str) -> xr.Dataset | None:
    path = case_file(case_dir(case, profile, USER_WORLD), key)
    return open_dataset(path) if path.exists() else None


def user_cases_with_results(profile: str, cases: Sequence[str] | None = None) -> list[str]:
    """The user cases (``cases``, default all) whose modes stage 05 saved.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str, optional
        The cases looked at (default: every user case).

    Returns
    -------
    list of str
        Those with a ``modal_id``, in their order.
    """
    from trussnb.io.params import user_cases

    return [c for c in (user_cases() if cases is None else cases)
            if case_file(case_dir(c, profile, USER_WORLD), "modal_id").exists()]


def user_summary(profile: str, cases: Sequence[str]) -> pd.DataFrame:
    """One row per user case: its baseline, the conversion its modes came from and why
    (stage 04's note: with or without reference sensors), the Eq. 10 fit on its own
    sensors (error std before and after [1e-4 m], against the sensors it was fitted on),
    the modes found and the twin's factors (E/ρ, G/E; a later visit: its baseline's).

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str
        The cases (each with a ``modal_id``).

    Returns
    -------
    pandas.DataFrame
        One row per case (None where a dataset is missing).
    """
    rows = {}
    for c in cases:
        m = _open(c, profile, "modal_id")
        g = _open(c, profile, "geometry_optimisation")
        t = _open(c, profile, "twin")
        disp = _open(c, profile, "displacement")
        rows[c] = {
            "baseline": (t.attrs.get("baseline", "") if t is not None else "") or "-",
            "conversion": m.attrs.get("conversion", ""),
            "why": m.attrs.get("conversion_note", disp.attrs.get("note", "") if disp else ""),
            "Eq. 10 before [1e-4 m]": 1e4 * float(g.error_initial) if g is not None else None,
            "Eq. 10 after [1e-4 m]": 1e4 * float(g.error_optimised) if g is not None else None,
            "modes found": int(m.sizes["mode"]),
            "twin E/rho factor": t.attrs["E_over_rho_factor"] if t is not None else None,
            "twin G/E factor": t.attrs["G_over_E_factor"] if t is not None else None}
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("case")


def user_modes(profile: str, cases: Sequence[str]) -> pd.DataFrame:
    """Every user case's found modes (:func:`found_modes_table`), one table.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str
        The cases (each with a ``modal_id``).

    Returns
    -------
    pandas.DataFrame
        Indexed by (case, mode); empty without cases.
    """
    parts = {c: found_modes_table(_open(c, profile, "modal_id")) for c in cases}
    return pd.concat(parts, names=["case", "mode"]) if parts else pd.DataFrame()


def user_changes(profile: str, cases: Sequence[str]) -> pd.DataFrame:
    """The later visits' modes against their baselines' (stage 06's ``twin`` of a visit:
    baseline and visit frequencies [Hz], the change [%], their MAC and the baseline
    twin's frequency [Hz]); empty when no case has a baseline.

    Parameters
    ----------
    profile : str
        The profile.
    cases : sequence of str
        The cases.

    Returns
    -------
    pandas.DataFrame
        :func:`trussnb.stages.tune.twin_table` of each later visit, indexed by
        (visit, mode).
    """
    from trussnb.stages.tune import twin_table

    parts = {}
    for c in cases:
        t = _open(c, profile, "twin")
        if t is not None and "frequency_change" in t:
            parts[f"{c} vs {t.attrs['baseline']}"] = twin_table(t)
    return pd.concat(parts, names=["visit", "mode"]) if parts else pd.DataFrame()

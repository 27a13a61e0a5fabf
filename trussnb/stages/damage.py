"""Stage 06b (notebook ``06_twin_tuning``): is there damage, and where.

On a damaged case — any Table 1 case but the undamaged one, or a user case's later
visit — its identified modes are tested against the undamaged (baseline) case's
(:func:`trussnb.method.detection.detect_change`), and every member of the twin tuned on
the undamaged case is screened for the one stiffness loss that best explains the
changes (:func:`trussnb.method.localisation.localise`). Nothing here reads the damage a
synthetic case was made with; the evaluation compares after the fact
(:func:`trussnb.evaluate.damage.damage_table`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io.method_params import DetectionParams, LocalisationParams
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.method.detection import ModeSet, detect_change
from trussnb.method.localisation import REDUCTIONS, damage_model, localise_change
from trussnb.io.worlds import world_of
from trussnb.stages.table import baseline_dataset, baseline_folder, folder_of, open_input

__all__ = ["assess_damage", "twin_damage_model", "damage_summary"]

#: Damage models built this session, by twin (the screen of every member is kept).
_MODELS: dict = {}


def twin_damage_model(twin: xr.Dataset, sensors, structure=None):
    """The undamaged twin (its tuned E, G, ρ; the SPEC truss's with its cross frames'
    factor, ``cross_frame_factor`` of stage 06) ready for localisation: the SPEC truss or,
    with ``structure`` (a :class:`~trussnb.model.structure_file.StructureFile`), a
    user's, its tracked modes those of the twin (``fe_mode``).

    Parameters
    ----------
    twin : xarray.Dataset
        Stage 06's ``twin`` (attributes ``tuned_E_Pa``, ``tuned_G_Pa``, ``tuned_rho``
        and, for the SPEC truss, ``cross_frame_factor``).
    sensors : array_like of int
        The measured sensors' nodes.
    structure : StructureFile, optional
        A user's structure (default: the SPEC truss).

    Returns
    -------
    DamageModel
        :func:`trussnb.method.localisation.damage_model` of that twin (made once
        per twin and sensors, then reused).
    """
    from trussnb.model.fe import FEModel, modal_analysis
    from trussnb.model.structure import build_truss

    a = twin.attrs
    key = (a["tuned_E_Pa"], a["tuned_G_Pa"], a["tuned_rho"], tuple(np.asarray(sensors)),
           None if structure is None else str(structure.path),
           float(a.get("cross_frame_factor", 1.0)))
    if key not in _MODELS:
        if structure is None:
            model, start, modes = FEModel.from_truss(build_truss()), None, None
        else:
            model = structure.fe_model()
            fe = modal_analysis(model, n_modes=min(40, int((~structure.fixed).sum())),
                                E=a["tuned_E_Pa"], G=a["tuned_G_Pa"], density=a["tuned_rho"])
            modes = twin.fe_mode.values.astype(int) - 1     # the same solve's first 40
            start = fe.shape.sel(node=np.asarray(sensors), dof="uz").values[modes]
        e = None
        if structure is None and float(a.get("cross_frame_factor", 1.0)) != 1.0:
            from trussnb.method.cross_frames import cross_frame_factors

            e = cross_frame_factors(model, float(a["cross_frame_factor"]))
        _MODELS[key] = damage_model(model, sensors, E=a["tuned_E_Pa"], G=a["tuned_G_Pa"],
                                    density=a["tuned_rho"], start_shapes=start, e_factors=e,
                                    modes=modes)
    return _MODELS[key]


def assess_damage(params, folder: str | Path | None = None, *, record: str = "whole"
                  ) -> xr.Dataset | None:
    """Detection and localisation on a damaged case (module docstring).

    Parameters
    ----------
    params : trussnb.io.params.Params
        ``detection.*`` (the test's level, an allowance for a frequency fall that is
        not damage, whether shapes are tested) and ``localisation.*`` (the
        interval's level, the candidates refined by exact solves).
    folder : path, optional
        The case folder (default: that of ``params``).
    record : str
        The ``modal_id`` record used.

    Returns
    -------
    xarray.Dataset or None
        Written as ``damage``; None for a user case without a baseline or a structure
        (nothing to compare with, or no twin to localise on), or without the modes'
        bootstrap (``modal.bootstrap: 0``, with a warning).
    """
    folder = folder_of(params, folder)
    world = world_of(params)
    if baseline_folder(params, folder) is None:
        return None              # the reference case, or a user case without a baseline
    if not world.spec_truss:
        from trussnb.io.case import USER_FILES
        from trussnb.model.structure_file import read_structure

        path = folder / USER_FILES["structure"]
        if not path.exists():
            return None          # no structure: no twin to localise on
    m_u, twin = (baseline_dataset(params, k, folder) for k in ("modal_id", "twin"))
    if not world.spec_truss:
        structure = read_structure(path)
        visit = open_input(folder, "twin")           # stage 06a: this visit's modes matched
        found = visit.found_mode.values.astype(int)
        if not (found > 0).any():
            return None
        twin = twin.isel(mode=np.flatnonzero(found > 0))
        modes_u, sel_d = twin.mode.values, found[found > 0]
        m_d = open_input(folder, "modal_id")
    else:
        structure = None
        m_d = open_input(folder, "modal_id")
        modes_u = sel_d = m_d.mode.values
    if "frequency_boot" not in m_u or "frequency_boot" not in m_d:
        import warnings

        warnings.warn("no bootstrap in the modes (modal.bootstrap: 0): without the modes' "
                      "uncertainty there is no test of damage and no localisation",
                      stacklevel=2)
        return None
    disp = open_input(folder, "displacement")
    sensors = np.asarray(disp.node.values, int)
    d_cfg, l_cfg = params.typed(DetectionParams), params.typed(LocalisationParams)
    mu = ModeSet.from_modal_id(m_u.sel(mode=list(modes_u)), record)
    md = ModeSet.from_modal_id(m_d.sel(mode=[int(k) for k in sel_d]), record)
    use = np.ones(len(mu.frequency), bool)
    if world.spec_truss:   # a band capped at the Nyquist frequency: another peak may be taken
        from trussnb.model.prior import tested_modes

        use = tested_modes(float(m_d.attrs["fs"]))
    test = detect_change(mu, md, alpha=d_cfg.alpha,
                         frequency_allowance=d_cfg.frequency_allowance,
                         use_shapes=d_cfg.use_shapes, use=use)
    measured = np.isfinite(mu.shapes).all(axis=0) & np.isfinite(md.shapes).all(axis=0)
    if structure is not None:                   # points on the structure's nodes only
        measured &= (sensors >= 1) & (sensors <= len(structure.xyz))
    dm = twin_damage_model(twin, sensors[measured], structure)
    loc = localise_change(dm, test, use, columns=measured, use_shapes=l_cfg.use_shapes,
                          level=l_cfg.level, n_refine=l_cfg.n_refine,
                          min_shape_gap=l_cfg.min_shape_gap)
    if l_cfg.use_shapes and np.all(dm.neighbour_gap[use] < l_cfg.min_shape_gap):
        import warnings

        warnings.warn("the localisation uses no mode's shape changes: every tracked mode has "
                      "another twin mode within localisation.min_shape_gap "
                      f"({l_cfg.min_shape_gap:g}; nearest "
                      f"{np.round(dm.neighbour_gap, 3).tolist()}), so it rests on the "
                      "frequency changes alone (the damage dataset's shape_used)", stacklevel=2)
    n_rank = len(loc.members)
    index = _captured_index(loc.members) if structure is None else np.zeros(n_rank, int)
    ds = xr.Dataset(
        {"frequency_change": ("mode", test.frequency_change,
                              cv.attrs("1", "f_damaged / f_undamaged - 1")),
         "frequency_change_se": ("mode", test.frequency_change_se,
                                 cv.attrs("1", "its standard error (bootstraps)")),
         "frequency_p": ("mode", test.frequency_p, cv.attrs("1", "one-sided p of the fall")),
         "mac_deficit": ("mode", test.mac_deficit, cv.attrs("1", "1 - MAC with the undamaged")),
         "mac_p": ("mode", test.mac_p, cv.attrs("1", "p of the deficit")),
         "candidate_member": ("rank", loc.members, cv.attrs("1", "member position (0-based) "
                                                             "in the model's member list")),
         "candidate_index": ("rank", index, cv.attrs("1", "captured-region member index "
                                                      "(Table 1's; 0: outside)")),
         "candidate_reduction": ("rank", loc.reduction, cv.attrs("1", "best E reduction")),
         "candidate_objective": ("rank", loc.objective, cv.attrs("1", "least J")),
         "candidate_group": ("rank", [" ".join(map(str, g)) for g in loc.group],
                             cv.attrs("1", "members the data cannot tell from it")),
         "profile": ("reduction", loc.profile, cv.attrs("1", "J of the best member"))},
        coords={"mode": ("mode", np.arange(1, len(mu.frequency) + 1),
                         cv.attrs("1", "tracked mode")),
                "tested": ("mode", use.astype(np.int8),
                           cv.attrs("1", "used in the test and the localisation (0: its "
                                         "band reaches the Nyquist frequency)")),
                "shape_used": ("mode", loc.shapes_used.astype(np.int8),
                               cv.attrs("1", "its shape changes in the localisation (0: not "
                                             "used, or the twin has another mode within "
                                             "localisation.min_shape_gap of it)")),
                "neighbour_gap": ("mode", dm.neighbour_gap,
                                  cv.attrs("1", "the twin's nearest other mode, "
                                                "min |f_j / f_k - 1|")),
                "rank": ("rank", np.arange(1, n_rank + 1), cv.attrs("1", "candidate rank")),
                "reduction": ("reduction", REDUCTIONS, cv.attrs("1", "E reduction"))},
        attrs={"detected": int(test.detected), "p_value": test.p_value,
               "alpha": test.alpha, "record": record,
               "reduction_interval": list(loc.interval), "level": loc.level,
               "localisable": int(loc.detectable), "n_observations": loc.n_obs,
               "single_member_fits": int(loc.fits),
               "cross_frame_factor": float(twin.attrs.get("cross_frame_factor", 1.0)),
               "cross_frame_note": str(twin.attrs.get("cross_frame_note",
                                                      "the twin of Eq. 13 alone")),
               "statistic": "one-sided frequency falls and MAC deficits, Sidak-adjusted "
                            "smallest p (trussnb.method.detection)"})
    cv.write_dataset(ds, case_file(folder, "damage"), settings=params.to_dict())
    return ds


def _captured_index(members) -> np.ndarray:
    """Table 1's captured-region member index of member positions (0 outside it)."""
    from trussnb.model.structure import build_truss

    t = build_truss()
    return np.array([t.members[int(m)].index for m in members], int)


def damage_summary(ds: xr.Dataset):
    """The ``damage`` dataset as two tables: per mode the frequency change with its
    interval and p-values, the twin's nearest other mode and whether its shape changes are
    in the localisation; and the ranked members with their reduction and group.

    Parameters
    ----------
    ds : xarray.Dataset
        Stage 06b's ``damage`` dataset.

    Returns
    -------
    tuple of pandas.DataFrame
        (modes, candidates).
    """
    import pandas as pd
    from scipy import stats

    z = stats.norm.ppf(0.5 + ds.attrs["level"] / 2)
    d, se = ds.frequency_change.values, ds.frequency_change_se.values
    modes = pd.DataFrame({"change [%]": 100 * d, "SE [%]": 100 * se,
                          "CI low [%]": 100 * (d - z * se), "CI high [%]": 100 * (d + z * se),
                          "p (fall)": ds.frequency_p.values,
                          "1 - MAC": ds.mac_deficit.values, "p (shape)": ds.mac_p.values,
                          "twin's nearest mode [%]": 100 * ds.neighbour_gap.values,
                          "shape changes localise": ds.shape_used.values.astype(bool)},
                         index=pd.Index(ds.mode.values, name="mode"))
    cand = pd.DataFrame({"member (Table 1; 0: none)": ds.candidate_index.values,
                         "FE member (position)": ds.candidate_member.values,
                         "reduction": ds.candidate_reduction.values,
                         "J": ds.candidate_objective.values,
                         "cannot tell from": ds.candidate_group.values},
                        index=pd.Index(ds["rank"].values, name="rank"))
    return modes, cand

"""Table 3 with each site compensation switched off in turn.

The same rendered cases (stage 00 once) are measured under several sets of
``compensation.*`` values, each in its own output root (the stage-00 files
are hard links, so nothing is rendered twice):

* ``none`` — every compensation off: the pipeline without site
  compensations (the reference's offset to one frame only, ``coarse``);
* ``all`` — every compensation on (the field world's defaults);
* ``no <name>`` — all on but one.

:func:`run_ablation` drives the batch; :func:`ablation_table` reads what it
wrote (``ablation.nc`` under the root), and :func:`trussnb.plots.plot_ablation`
draws it. Evaluation code: it reads the truth's Table 3, after the fact.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import FILES, VIDEO_STEM, case_file
from trussnb.io.paths import case_dir

__all__ = ["CONFIGS", "VARIANTS", "STAGE00_FILES", "run_ablation", "collect", "ablation_table"]

#: The compensations and the value that switches each off.
SWITCHES = {"camera motion": ("compensation.camera_motion", "false"),
            "rolling shutter": ("compensation.readout_s", "0"),
            "lens": ("compensation.distortion", "'off'"),   # quoted: YAML reads off as false
            "frame stamps": ("compensation.frame_stamps", "false"),
            "reference clock": ("compensation.reference_clock", "coarse")}

#: name → the ``--set`` overrides of that configuration.
CONFIGS: dict[str, dict[str, str]] = {
    "none": dict(SWITCHES.values()),
    "all": {},
    **{f"no {k}": dict([v]) for k, v in SWITCHES.items()},
}

#: Further configurations, run only when named (not part of the ablation's default set):
#: the lens calibrated without a target, jointly with the DLT (item 2 (b)).
VARIANTS: dict[str, dict[str, str]] = {
    "lens from points": {"compensation.distortion": "points"},
}

#: What stage 00 writes (shared by every configuration).
STAGE00_FILES = (f"{VIDEO_STEM}.mp4", f"{VIDEO_STEM}.avi", FILES["picked_points"], FILES["sensor_points"],
                 FILES["fixed_points"], FILES["lens_target"], FILES["reference_displacement"],
                 FILES["truth"], FILES["truth_camera"], FILES["truth_modes"], FILES["manifest"])


def _link_stage00(src: Path, dst: Path) -> None:
    dst.mkdir(parents=True, exist_ok=True)
    for name in STAGE00_FILES:
        s, d = src / name, dst / name
        if s.exists() and not d.exists():
            os.link(s, d)


def _batch(root: Path, args: list[str]) -> int:
    env = {**os.environ, "TRUSSNB_OUTPUTS": str(root)}
    return subprocess.call([sys.executable, "-m", "trussnb", "batch", *args], env=env)


def run_ablation(root: str | Path, *, cases: list[str], profile: str = "quick",
                 world: str = "field", seeds: str = "report", jobs: int = 2,
                 configs: list[str] | None = None, extra: list[str] | None = None) -> Path:
    """Run the batch once per configuration; returns the path of ``ablation.nc``.

    ``all`` runs first and renders the cases; the others link its stage-00 files.
    A configuration whose batch fails is recorded as missing (NaN), not fatal.

    Parameters
    ----------
    root : path
        The ablation's folder: one output root per configuration below it
        (``root/<config>``, spaces as ``_``) and ``ablation.nc``.
    cases : list of str
        The cases every configuration runs.
    profile, world : str, optional
        The batch's profile and world.
    seeds : str, optional
        The batch's ``--seeds`` role.
    jobs : int, optional
        The batch's parallel jobs.
    configs : list of str, optional
        Names of :data:`CONFIGS` or :data:`VARIANTS` (default: every configuration
        of :data:`CONFIGS`); ``all`` is always run, first.
    extra : list of str, optional
        Further command-line arguments of every batch.

    Returns
    -------
    Path
        ``root / "ablation.nc"``: :func:`collect`'s dataset.
    """
    root = Path(root)
    names = list(configs or CONFIGS)
    unknown = [n for n in names if n not in CONFIGS and n not in VARIANTS]
    if unknown:
        raise ValueError(f"unknown ablation configuration(s) {unknown}; "
                         f"known: {[*CONFIGS, *VARIANTS]}")
    if "all" in names:
        names.remove("all")
    names.insert(0, "all")
    common = ["--profile", profile, "--world", world, "--seeds", seeds, "--jobs", str(jobs),
              "--no-report", "--quiet", "--cases", *cases, *(extra or [])]
    for name in names:
        sets = [x for k, v in {**CONFIGS, **VARIANTS}[name].items() for x in ("--set", f"{k}={v}")]
        out = root / name.replace(" ", "_")
        if name != "all":
            for c in cases:
                _link_stage00(case_dir(c, profile, world, root=root / "all"),
                              case_dir(c, profile, world, root=out))
        rc = _batch(out, common + sets)
        print(f"ablation {name}: batch exit {rc}", flush=True)
    ds = collect(root, cases=cases, profile=profile, world=world, configs=names)
    path = root / "ablation.nc"
    cv.write_dataset(ds, path, settings={"profile": profile, "world": world, "seeds": seeds,
                                         "cases": cases})
    return path


def collect(root: str | Path, *, cases: list[str], profile: str = "quick",
            world: str = "field", configs: list[str] | None = None) -> xr.Dataset:
    """Table 3 error std [m] (config, case, conversion) of an ablation's output roots.

    Parameters
    ----------
    root : path
        The ablation's folder (as for :func:`run_ablation`).
    cases : list of str
        The cases.
    profile, world : str, optional
        Where each root keeps the cases.
    configs : list of str, optional
        The configurations (default: every one of :data:`CONFIGS`).

    Returns
    -------
    xarray.Dataset
        ``error_std`` (config, case, conversion) [m], NaN where a case's ``table3``
        is missing.

    Raises
    ------
    FileNotFoundError
        No ``table3`` under any root.
    """
    root = Path(root)
    names = list(configs or CONFIGS)
    conversions = None
    table = {}
    for name in names:
        for c in cases:
            f = case_file(case_dir(c, profile, world, root=root / name.replace(" ", "_")), "table3")
            if f.exists():
                t = cv.open_dataset(f)
                conversions = conversions or [str(x) for x in t.conversion.values]
                table[name, c] = dict(zip(map(str, t.conversion.values), t.error_std.values))
    if conversions is None:
        raise FileNotFoundError(f"no {FILES['table3']} under {root}")
    err = np.full((len(names), len(cases), len(conversions)), np.nan)
    for (name, c), row in table.items():
        err[names.index(name), cases.index(c)] = [row.get(k, np.nan) for k in conversions]
    return xr.Dataset(
        {"error_std": (("config", "case", "conversion"), err,
                       cv.attrs("m", "Table 3 error std (x and z mean)"))},
        coords={"config": ("config", names, cv.attrs("1", "compensations switched")),
                "case": ("case", list(cases), cv.attrs("1", "Table 1 case")),
                "conversion": ("conversion", conversions, cv.attrs("1", "Table 3 method"))})


def ablation_table(path: str | Path, conversions=("OPTME_INV", "proposed", "OPTME_MX")):
    """The ablation as a pandas table [1e-4 m]: mean over cases per config, with the
    proposed method's cut against un-optimised INV without any compensation.

    Parameters
    ----------
    path : path
        An ``ablation.nc`` (:func:`run_ablation`).
    conversions : sequence of str, optional
        The Table 3 conversions shown; ``OPTME_INV`` and ``proposed`` are needed for
        the cut.

    Returns
    -------
    pandas.DataFrame
        One row per configuration, one column per conversion [1e-4 m] and the cuts
        [%] against ``OPTME_INV`` of configuration ``none`` (NaN without it), rounded
        to 3 decimals.
    """
    import pandas as pd

    ds = cv.open_dataset(path)
    m = 1e4 * ds.error_std.mean("case", skipna=True)
    df = pd.DataFrame({k: m.sel(conversion=k).values for k in conversions},
                      index=[str(x) for x in ds.config.values])
    base = float(m.sel(config="none", conversion="OPTME_INV")) if "none" in df.index else np.nan
    df["proposed cut vs INV, none [%]"] = 100 * (1 - df["proposed"] / base)
    if "OPTME_MX" in df:
        df["MX cut vs INV, none [%]"] = 100 * (1 - df["OPTME_MX"] / base)
    df.index.name = f"mean of {ds.sizes['case']} cases"
    return df.round(3)

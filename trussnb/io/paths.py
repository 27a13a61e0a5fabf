"""Paths anchored to the project, so notebooks, papermill and pytest agree.

``TRUSSNB_OUTPUTS`` (environment) moves the output folder and
``TRUSSNB_PARAMS`` the parameter folder, e.g. for tests or a batch on a
cluster; papermill kernels inherit both.
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["PROJ_ROOT", "PARAMS_DIR", "NOTEBOOKS_DIR", "outputs_dir", "params_root",
           "case_dir", "profile_dir"]

PROJ_ROOT = Path(__file__).resolve().parents[2]
PARAMS_DIR = PROJ_ROOT / "params"
NOTEBOOKS_DIR = PROJ_ROOT / "notebooks"


def outputs_dir() -> Path:
    """The output folder: ``$TRUSSNB_OUTPUTS`` or ``<project>/outputs``.

    Returns
    -------
    Path
        The folder (read from the environment at each call; not created).
    """
    return Path(os.environ.get("TRUSSNB_OUTPUTS", PROJ_ROOT / "outputs"))


def params_root() -> Path:
    """The parameter folder: ``$TRUSSNB_PARAMS`` or ``<project>/params``.

    Returns
    -------
    Path
        The folder (read from the environment at each call).
    """
    return Path(os.environ.get("TRUSSNB_PARAMS", PARAMS_DIR))


def profile_dir(profile: str = "full", world: str = "paper", root: str | Path | None = None) -> Path:
    """``outputs`` for the full profile, ``outputs/<profile>`` otherwise (the paper
    world); ``outputs/<world>/<profile>`` for any other world. ``root`` replaces
    ``outputs`` (e.g. one root per configuration of an ablation).

    Parameters
    ----------
    profile : str, optional
        The profile (``"full"``, ``"quick"``).
    world : str, optional
        The world (``"paper"``, ``"field"``, ``"user"`` ...).
    root : path, optional
        The folder in place of :func:`outputs_dir`.

    Returns
    -------
    Path
        The profile's folder (not created).
    """
    base = Path(root) if root is not None else outputs_dir()
    if world != "paper":
        return base / world / profile
    return base if profile == "full" else base / profile


def case_dir(case: str, profile: str = "full", world: str = "paper",
             root: str | Path | None = None) -> Path:
    """``outputs/<case>`` for the full profile, ``outputs/quick/<case>`` for quick
    (the paper world); ``outputs/field/<profile>/<case>`` in the field world.

    Profiles and worlds never overwrite each other's results.

    Parameters
    ----------
    case : str
        The case's name.
    profile, world : str, optional
        As for :func:`profile_dir`.
    root : path, optional
        The folder in place of :func:`outputs_dir`.

    Returns
    -------
    Path
        ``profile_dir(profile, world, root) / case`` (not created).
    """
    return profile_dir(profile, world, root) / case

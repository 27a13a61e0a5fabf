"""Paths anchored to the project, so notebooks, papermill and pytest agree.

``TRUSSNB_OUTPUTS`` (environment) moves the output folder, e.g. for tests.
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["PROJ_ROOT", "PARAMS_DIR", "NOTEBOOKS_DIR", "outputs_dir", "case_dir"]

PROJ_ROOT = Path(__file__).resolve().parents[1]
PARAMS_DIR = PROJ_ROOT / "params"
NOTEBOOKS_DIR = PROJ_ROOT / "notebooks"


def outputs_dir() -> Path:
    """The output folder: ``$TRUSSNB_OUTPUTS`` or ``<project>/outputs``."""
    return Path(os.environ.get("TRUSSNB_OUTPUTS", PROJ_ROOT / "outputs"))


def case_dir(case: str, profile: str = "full") -> Path:
    """``outputs/<case>`` for the full profile, ``outputs/quick/<case>`` for quick.

    The two profiles never overwrite each other's results.
    """
    base = outputs_dir() if profile == "full" else outputs_dir() / profile
    return base / case

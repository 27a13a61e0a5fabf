"""Progress bars: one switch for every long loop of the package.

A bar is shown when the caller asks for one (``progress=True``) and the
environment does not switch bars off: ``TRUSSNB_PROGRESS=0``, which the
batch sets for the notebook kernels it starts (and the test suite for
nbval's), so that a saved notebook never keeps a half-drawn bar.
"""
from __future__ import annotations

import os

from tqdm.auto import tqdm

__all__ = ["bar", "bars_enabled"]


def bars_enabled(progress: bool = True) -> bool:
    """Whether a bar asked for with ``progress`` is shown.

    Parameters
    ----------
    progress : bool, optional
        The caller's wish.

    Returns
    -------
    bool
        ``progress``, unless ``TRUSSNB_PROGRESS=0`` switches every bar off.
    """
    return bool(progress) and os.environ.get("TRUSSNB_PROGRESS", "1") != "0"


def bar(*, total: int, desc: str, unit: str, progress: bool = True, **kw) -> tqdm:
    """A tqdm bar (notebook-aware in Jupyter), disabled as :func:`bars_enabled` says.

    Parameters
    ----------
    total : int
        The bar's length.
    desc, unit : str
        Its label and the unit of a step.
    progress : bool, optional
        Show it (if :func:`bars_enabled` allows).
    **kw
        Passed on to tqdm.

    Returns
    -------
    tqdm.tqdm
        The bar (disabled: it draws nothing).
    """
    return tqdm(total=total, desc=desc, unit=unit, disable=not bars_enabled(progress), **kw)

"""Dataset conventions: names, attributes, one writer and one reader.

Every dataset trussnb writes follows these rules:

* dimension names in lower_snake: ``time``, ``node``, ``component``,
  ``dof``, ``mode``, ``feature``, ``axis``, ``point``, ``case``;
* every data variable and coordinate carries ``units`` and ``long_name``
  (the writer refuses a dataset that does not);
* the settings that produced it are stored as a JSON string in the
  ``settings_json`` attribute (netCDF cannot hold dicts or bools);
* files are netCDF-4 written with the ``h5netcdf`` engine, first to a
  temporary file beside the target and then renamed, so a crash never leaves
  a half-written dataset.
"""
from __future__ import annotations

import contextlib
import json
import sys
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import xarray as xr

__all__ = ["DIMS", "COMPONENTS", "attrs", "write_dataset", "open_dataset", "settings_of",
           "ENGINE", "modal_estimate"]

ENGINE = "h5netcdf"

#: Dimension names used across the package.
DIMS = {
    "time": "time", "node": "node", "component": "component", "dof": "dof",
    "mode": "mode", "feature": "feature", "axis": "axis", "point": "point",
    "case": "case", "frequency": "frequency", "member": "member",
}

#: Displacement components, in the order of the structure's axes.
COMPONENTS = ("x", "y", "z")


def attrs(units: str, long_name: str, **extra: Any) -> dict[str, Any]:
    """The attribute dict every variable carries: ``units`` and ``long_name``.

    Parameters
    ----------
    units : str
        The variable's units (``"m"``, ``"px"``, ``"1"`` ...).
    long_name : str
        What it is, in words.
    **extra
        Further attributes, added as given.

    Returns
    -------
    dict
        ``{"units": units, "long_name": long_name, **extra}``.
    """
    return {"units": units, "long_name": long_name, **extra}


def modal_estimate(modal: xr.Dataset, quantity: str = "frequency") -> xr.DataArray:
    """A ``modal_id``'s estimate of each mode by the case's estimator (``modal.method``).

    Stage 05 stores the FDD/EFDD estimates always (``frequency_efdd``,
    ``damping_efdd``); with ``modal.method: ssi`` also SSI-cov's and the one the
    case's estimator gives, ``frequency_estimate`` and ``damping_estimate``: SSI's
    where SSI identified the mode, else EFDD's. This returns the latter where it is
    stored, else the EFDD variable (the other methods' estimate, and a ``modal_id``
    written before the variable existed).

    Parameters
    ----------
    modal : xarray.Dataset
        A ``modal_id`` (all records, or one selected).
    quantity : {"frequency", "damping"}, optional
        The estimate wanted.

    Returns
    -------
    xarray.DataArray
        ``{quantity}_estimate`` if present, else ``{quantity}_efdd``.

    Raises
    ------
    ValueError
        ``quantity`` is neither "frequency" nor "damping".
    """
    if quantity not in ("frequency", "damping"):
        raise ValueError(f"quantity must be 'frequency' or 'damping', got {quantity!r}")
    key = f"{quantity}_estimate"
    return modal[key] if key in modal.variables else modal[f"{quantity}_efdd"]


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _check(ds: xr.Dataset) -> None:
    missing = [name for name, var in {**ds.data_vars, **ds.coords}.items()
               if not {"units", "long_name"} <= set(var.attrs)]
    if missing:
        raise ValueError(f"variables without units/long_name: {sorted(map(str, missing))}")


@contextlib.contextmanager
def _no_distributed_import():
    """Keep ``to_netcdf`` from importing dask.distributed (0.7 s on this machine) to ask
    whether a distributed client holds the write lock: in a process that has not
    imported it, none can (the batch's Dask workers have it imported already, and
    are left alone)."""
    if "distributed" in sys.modules:
        yield
        return
    sys.modules["distributed"] = None            # an import of it raises ImportError
    try:
        yield
    finally:
        if sys.modules.get("distributed", 0) is None:
            del sys.modules["distributed"]
        if sys.modules.get("dask.distributed", 0) is None:
            del sys.modules["dask.distributed"]
        base = sys.modules.get("dask.base")      # dask caches "no distributed": forget it,
        if base is not None and getattr(base, "_DISTRIBUTED_AVAILABLE", None) is False:
            base._DISTRIBUTED_AVAILABLE = None   # so a Client made later is still found


def write_dataset(ds: xr.Dataset, path: str | os.PathLike, *,
                  settings: Mapping[str, Any] | None = None) -> Path:
    """Write ``ds`` to ``path`` (netCDF-4, h5netcdf) atomically.

    Parameters
    ----------
    ds : xarray.Dataset
        Every variable and coordinate must carry ``units`` and ``long_name``.
    path : path-like
        Target file; its folder is created if needed.
    settings : mapping, optional
        Stored as JSON in the ``settings_json`` attribute.

    Returns
    -------
    Path
        ``path``, written (boolean variables stored as int8).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np, xarray as xr
    >>> from trussnb.io.conventions import attrs, open_dataset, settings_of, write_dataset
    >>> ds = xr.Dataset({"f": ("mode", np.array([4.25, 26.5]), attrs("Hz", "frequency"))},
    ...                 coords={"mode": ("mode", [1, 2], attrs("1", "mode number"))})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_dataset(ds, Path(tmp) / "modes.nc", settings={"fs": 120.0})
    ...     back = open_dataset(path)
    >>> back["f"].values.tolist(), back["f"].attrs["units"], settings_of(back)
    ([4.25, 26.5], 'Hz', {'fs': 120.0})
    """
    _check(ds)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = ds.copy()
    if settings is not None:
        ds.attrs["settings_json"] = json.dumps(_jsonable(settings), sort_keys=True)
    for name, var in ds.variables.items():  # netCDF cannot store bools
        if var.dtype == bool:
            ds[name] = var.astype(np.int8)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with _no_distributed_import():
            ds.to_netcdf(tmp, engine=ENGINE, invalid_netcdf=False)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def open_dataset(path: str | os.PathLike) -> xr.Dataset:
    """Read a dataset written by :func:`write_dataset` (loaded into memory).

    Parameters
    ----------
    path : path-like
        The netCDF file.

    Returns
    -------
    xarray.Dataset
        Its contents, loaded; the file is closed.

    Raises
    ------
    FileNotFoundError
        There is no file at ``path``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np, xarray as xr
    >>> from trussnb.io.conventions import attrs, open_dataset, write_dataset
    >>> ds = xr.Dataset({"u": ("time", np.arange(3.0), attrs("mm", "displacement"))},
    ...                 coords={"time": ("time", [0.0, 0.5, 1.0], attrs("s", "time"))})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     back = open_dataset(write_dataset(ds, Path(tmp) / "u.nc"))
    >>> back["u"].values.tolist(), back["time"].attrs["units"]
    ([0.0, 1.0, 2.0], 's')
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no dataset at {path}")
    with xr.open_dataset(path, engine=ENGINE) as ds:
        return ds.load()


def settings_of(ds: xr.Dataset) -> dict[str, Any]:
    """The settings stored with ``ds`` (empty dict if none).

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset, e.g. one read by :func:`open_dataset`.

    Returns
    -------
    dict
        Its ``settings_json`` attribute, decoded.
    """
    return json.loads(ds.attrs.get("settings_json", "{}"))

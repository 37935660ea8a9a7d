"""Saving and loading scan results as NetCDF, and the checks of a path before long work."""

from __future__ import annotations

import os
import tempfile

import numpy as np

from .._validation import shown

__all__ = ["check_folder", "check_writable", "load", "save"]


#: How :func:`save` writes: NetCDF4 (HDF5) through the netCDF4 library, a dependency, whatever
#: xarray would pick by default (scipy's NetCDF3 writer where netCDF4 is absent, which has no
#: int64 and stores counts and survival times as int32).
ENGINE = "netcdf4"
FORMAT = "NETCDF4"


def _path(path, name: str = "path") -> str:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"{name}={shown(path)} must be a file path (str or pathlib.Path)")
    path = os.fspath(path)
    if not path:
        raise ValueError(f"{name}='' is empty; give a file path")
    if "\0" in path:
        raise ValueError(f"{name}={path!r} holds a null character, which no file name can; give a file path")
    return path


def check_writable(path, name: str = "path", *, netcdf: bool = True) -> str:
    """Refuse, before any long work, a result path that cannot be written: a folder, a file in a
    folder that does not exist, or in one where nothing can be created (a probe file is made
    there and removed); for a NetCDF file (``netcdf``) also a name with a backslash.  Returns
    ``path`` as a string.

    Raises
    ------
    FileNotFoundError
        The folder does not exist.
    ValueError
        ``path`` is a folder, or its folder is not writable.
    """
    path = _path(path, name)
    if netcdf and "\\" in path and os.sep == "/":
        raise ValueError(f"{name}={path!r} holds a backslash, which the NetCDF (HDF5) library writes as a "
                         "folder separator; use '/' between folders and no backslash in file names")
    if os.path.isdir(path):
        raise ValueError(f"{name}={path!r} is a folder; give a file name in it, e.g. "
                         f"{os.path.join(path, 'result.nc')!r}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{name}={path!r}: the folder {folder!r} does not exist; create it first")
    _probe(folder, path, name)
    return path


def _probe(folder: str, path: str, name: str) -> None:
    """Create and remove a file in ``folder``: refuse ``path`` (option ``name``) if it cannot."""
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".taichi-pend-probe-")
    except OSError as exc:
        raise ValueError(f"{name}={path!r}: nothing can be written in {folder!r} ({exc.strerror}); "
                         "give a writable location") from None
    os.close(fd)
    os.unlink(probe)


def check_folder(path, name: str = "path") -> str:
    """Refuse, before any long work, an output folder that cannot be made or written in: a file
    of that name, or a folder (or the nearest existing parent) where nothing can be created."""
    path = _path(path, name)
    if os.path.exists(path) and not os.path.isdir(path):
        raise ValueError(f"{name}={path!r} is a file; give a folder")
    existing = os.path.abspath(path)
    while not os.path.isdir(existing):
        existing = os.path.dirname(existing)
    _probe(existing, path, name)
    return path


def save(ds, path) -> None:
    """Write a scan result to ``path`` as NetCDF4 with the netCDF4 engine, atomically (through
    ``path + ".part"``, removed if the write fails); every variable keeps its dtype (int64
    included).  A path that cannot be written is refused first (:func:`check_writable`)."""
    import xarray as xr

    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"save(ds, path): ds must be an xarray.Dataset (a result), got {type(ds).__name__}")
    path = check_writable(_path(path))
    tmp = path + ".part"
    try:
        ds.to_netcdf(tmp, engine=ENGINE, format=FORMAT)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def load(path):
    """Read a scan result written by :func:`save` or ``Dataset.to_netcdf`` (any engine) into
    memory; integer variables come back as int64 also from NetCDF3 files.

    Raises
    ------
    FileNotFoundError
        No file at ``path``.
    ValueError
        ``path`` is a folder, not a NetCDF file (or a truncated or damaged one), or NetCDF
        that taichi-pend did not write (no ``config_fingerprint`` attribute).
    """
    import xarray as xr

    path = _path(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"no scan result at {path!r}")
    if os.path.isdir(path):
        raise ValueError(f"{path!r} is a folder, not a result file; give the .nc file of a scan")
    error = None
    try:
        ds = xr.load_dataset(path)
    except (ValueError, OSError, RuntimeError, KeyError, IndexError) as exc:  # netCDF4, HDF5, xarray
        error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if error is not None:
        what = "not NetCDF" if "match in any of xarray" in error else f"truncated or damaged: {error}"
        raise ValueError(f"{path!r} cannot be read as a taichi-pend result ({what}); give a .nc file "
                         "written by tp.save or taichi-pend")
    if "config_fingerprint" not in ds.attrs:
        raise ValueError(f"{path!r} is NetCDF but not a taichi-pend result (no config_fingerprint attribute); "
                         "give a file written by tp.save or taichi-pend")
    # NetCDF3 (scipy's writer, which xarray uses when netCDF4/h5netcdf are absent and a file is
    # written with to_netcdf's defaults) stores int64 as int32: counts and survival times come
    # back as the int64 a scan returns
    for name, var in ds.data_vars.items():
        if var.dtype.kind in "iu" and var.dtype != np.int64:
            ds[name] = var.astype(np.int64)
    return ds

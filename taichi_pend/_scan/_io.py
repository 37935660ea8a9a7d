"""Saving and loading scan results as NetCDF."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["load", "save"]


#: How :func:`save` writes: NetCDF4 (HDF5) through the netCDF4 library, a dependency, whatever
#: xarray would pick by default (scipy's NetCDF3 writer where netCDF4 is absent, which has no
#: int64 and stores counts and survival times as int32).
ENGINE = "netcdf4"
FORMAT = "NETCDF4"


def save(ds, path) -> None:
    """Write a scan result to ``path`` as NetCDF4 with the netCDF4 engine, atomically (through
    ``path + ".part"``); every variable keeps its dtype (int64 included)."""
    path = os.fspath(path)
    tmp = path + ".part"
    ds.to_netcdf(tmp, engine=ENGINE, format=FORMAT)
    os.replace(tmp, path)


def load(path):
    """Read a scan result written by :func:`save` or ``Dataset.to_netcdf`` (any engine) into
    memory; integer variables come back as int64 also from NetCDF3 files."""
    import xarray as xr

    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"no scan result at {path!r}")
    ds = xr.load_dataset(path)
    # NetCDF3 (scipy's writer, which xarray uses when netCDF4/h5netcdf are absent and a file is
    # written with to_netcdf's defaults) stores int64 as int32: counts and survival times come
    # back as the int64 a scan returns
    for name, var in ds.data_vars.items():
        if var.dtype.kind in "iu" and var.dtype != np.int64:
            ds[name] = var.astype(np.int64)
    return ds

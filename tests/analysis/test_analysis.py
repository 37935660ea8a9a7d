"""The best cell of a scan: a maximal cell, with a documented rule among ties."""

import numpy as np
import pytest
import xarray as xr

from taichi_pend._analysis._stats import best_cell


def _p(values, **coords):
    return xr.DataArray(np.asarray(values, float), dims=list(coords), coords=coords)


def test_tied_maxima_give_one_maximal_cell_first_in_c_order():
    # the maxima are (100, 500) and (150, 400); their first omega_min and first omega_max, taken
    # apart, would name (100, 400) where p = 0.5
    p = _p([[0.5, 1.0], [1.0, 0.5]], omega_min=[100.0, 150.0], omega_max=[400.0, 500.0])
    cell = best_cell(p)
    assert cell == {"omega_min": 100.0, "omega_max": 500.0}
    assert float(p.sel(cell)) == 1.0
    # ranked along omega_max first, the other maximal cell comes first
    assert best_cell(p, order=("omega_max", "omega_min")) == {"omega_max": 400.0, "omega_min": 150.0}


def test_best_cell_in_three_dimensions_ignores_nan():
    rng = np.random.default_rng(0)
    values = rng.integers(0, 3, (3, 4, 2)) / 4.0  # many ties
    values[0, 0, 0] = np.nan
    p = _p(values, omega_min=[100.0, 150.0, 200.0], omega_max=[400.0, 450.0, 500.0, 550.0], n_sines=[10, 100])
    cell = best_cell(p)
    assert set(cell) == {"omega_min", "omega_max", "n_sines"}
    assert float(p.sel(cell)) == np.nanmax(values)
    first = np.argwhere(values == np.nanmax(values))[0]
    assert cell == {d: p[d].values[i].item() for d, i in zip(p.dims, first, strict=True)}
    assert isinstance(cell["n_sines"], int) and isinstance(cell["omega_min"], float)


def test_best_cell_refuses_what_has_no_maximum():
    with pytest.raises(ValueError, match="no finite p"):
        best_cell(_p([np.nan, np.nan], omega_min=[1.0, 2.0]))
    with pytest.raises(ValueError, match="order=.*'length'"):
        best_cell(_p([0.1, 0.2], omega_min=[1.0, 2.0]), order=("length",))
    assert best_cell(xr.DataArray(0.5)) == {}

"""Other frequency spectra and amplitude laws against the general A_c (``taichi-pend reproduce
--only spectra``)."""

from __future__ import annotations

import numpy as np

from ..._analysis._amplitudes import combined_fingerprint
from ..._analysis._bootstrap import threshold_intervals
from ..._physics import critical_amplitude
from ..._scan._thresholds import thresholds, thresholds_fingerprint
from .._fig5_thresholds import N_BOOT
from .._figures import save_figure
from .._tables import markdown_table
from ._common import BEYOND_N

__all__ = ["SPECTRA", "spectra_analysis", "spectra_config", "spectra_figure", "spectra_fingerprint", "spectra_report",
           "spectra_run"]

#: (frequency_law, amplitude_exponent) of the ``spectra`` experiment: the paper's, the other
#: laws with a_i = A, and the uniform law with a_i growing and falling with omega_i.
SPECTRA = (("uniform", 0.0), ("log-uniform", 0.0), ("normal", 0.0), ("comb", 0.0), ("uniform", -2.0),
           ("uniform", 2.0))


def _label(law, alpha) -> str:
    return law if alpha == 0.0 else f"{law}, α = {alpha:g}"


def spectra_config(quick: bool, model: str) -> dict:
    """``{"parts": [tp.thresholds keywords per spectrum]}``: N = 10 and 40, the default bracket
    [0, 3] (the general A_c is what is tested, so the search does not assume it)."""
    base = dict(omega_min=300.0, omega_max=600.0, n_sines=list(BEYOND_N), length=9.8, n_runs=20 if quick else 200,
                seed=5, model=model)
    return {"parts": [dict(base, frequency_law=law, amplitude_exponent=alpha) for law, alpha in SPECTRA]}


def spectra_fingerprint(cfg: dict) -> str:
    """The combination of each part's ``tp.thresholds`` fingerprint, in order."""
    return combined_fingerprint(thresholds_fingerprint(**part) for part in cfg["parts"])


def spectra_run(parts, progress=None):
    """``tp.thresholds`` of each part, joined along ``spectrum`` (coordinates ``frequency_law``
    and ``amplitude_exponent`` over it)."""
    import xarray as xr

    runs = [thresholds(**part, progress=progress) for part in parts]
    labels = [_label(p["frequency_law"], p["amplitude_exponent"]) for p in parts]
    out = xr.concat(runs, dim="spectrum", combine_attrs="drop_conflicts")
    out = out.assign_coords(spectrum=labels, frequency_law=("spectrum", [p["frequency_law"] for p in parts]),
                            amplitude_exponent=("spectrum", [float(p["amplitude_exponent"]) for p in parts]))
    out.attrs["config_fingerprint"] = combined_fingerprint(r.attrs["config_fingerprint"] for r in runs)
    return out


def spectra_analysis(ds):
    """The spectra experiment's analysis, which its figure and report read: per (spectrum, N),
    A0 / A_c (the law's own A_c) with its bootstrap interval, and the paper's uniform-law A_c
    over the law's."""
    a0 = threshold_intervals(ds, n_boot=N_BOOT[int(ds.attrs["n_runs"]) < 1000])
    rows = {}
    for spectrum in ds.spectrum.values:
        for n in ds.n_sines.values:
            ac = float(ds.A_c.sel(spectrum=spectrum, n_sines=n))
            cell = a0.sel(spectrum=spectrum, n_sines=n)
            paper = float(critical_amplitude(omega_min=float(ds.omega_min), omega_max=float(ds.omega_max),
                                             n_sines=int(n), length=float(ds.length), g=float(ds.attrs["g"])))
            rows[(str(spectrum), int(n))] = dict(a0=float(cell.A0) / ac, low=float(cell.A0_low) / ac,
                                                 high=float(cell.A0_high) / ac, paper=paper / ac)
    return rows


def spectra_figure(ds, out_dir, model, analysis=None):
    """A0 / A_c of each spectrum and N with its interval; open markers: the paper's A_c / the law's."""
    import matplotlib.pyplot as plt

    rows = spectra_analysis(ds) if analysis is None else analysis
    labels = [str(s) for s in ds.spectrum.values]
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    x = np.arange(len(labels))
    for k, n in enumerate(int(n) for n in ds.n_sines.values):
        r = [rows[(lab, n)] for lab in labels]
        shift = (k - 0.5) * 0.15
        line = ax.errorbar(x + shift, [v["a0"] for v in r], yerr=[[v["a0"] - v["low"] for v in r],
                                                                  [v["high"] - v["a0"] for v in r]],
                           fmt="o", capsize=3, label=rf"$A_0/A_c$, N = {n}")
        ax.plot(x + shift, [v["paper"] for v in r], "s", mfc="none", color=line.lines[0].get_color(),
                label=f"paper's $A_c$ / the law's, N = {n}")
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_xticks(x, labels, rotation=20)
    ax.set_ylabel(r"ratio to the law's general $A_c$")
    ax.legend(fontsize="small")
    ax.set_title(rf"Other spectra: the general $A_c = \sqrt{{2\omega_0^2 / (N \langle c^2 \omega^{{-2}}\rangle)}}$ "
                 rf"({model} model, $N_{{run}} = {int(ds.attrs['n_runs'])}$)", fontsize=10)
    return save_figure(fig, out_dir, f"beyond-spectra-{model}")


def spectra_report(ds, model, analysis=None) -> str:
    rows = spectra_analysis(ds) if analysis is None else analysis
    table = markdown_table(("spectrum", "N", "A0 / A_c (the law's)", "95 % interval", "paper's A_c / the law's"),
                           [(spectrum, n, f"{r['a0']:.3f}", f"{r['low']:.3f}–{r['high']:.3f}", f"{r['paper']:.3f}")
                            for (spectrum, n), r in rows.items()])
    ratios = [r["a0"] for r in rows.values() if np.isfinite(r["a0"])]
    spread = [r["paper"] for r in rows.values()]
    return ("a_i = A (ω_i / sqrt(ω_min ω_max))^α; the general A_c = sqrt(2 ω0² / (N ⟨c² ω⁻²⟩)) of each law. "
            f"Measured: A0 / A_c lies in {min(ratios):.3f}–{max(ratios):.3f} over the spectra and N, where the "
            f"paper's uniform-law formula would be off by a factor {min(spread):.2f}–{max(spread):.2f}.\n\n"
            + table)


r"""Beyond the paper: what friction does, how much of the members' spread of thresholds their
own frequencies explain, and whether survival lasts past the paper's horizon.  Each experiment's
configuration, cache key, figure and report section (``taichi-pend reproduce --only beyond``).

* ``damping``: every member's threshold A*_r at N = 10 and 40, omega in [300, 600] rad/s,
  l = g, for friction rates gamma from 0 to 1.5 1/s; A0 / A_c (the median threshold, with its
  bootstrap interval) and p at A = A_c (Wilson interval) against gamma, beside the time the
  undriven pendulum takes to fall (friction slows it: from gamma ~ 1.7 1/s on it stands the
  10 s of tau_max even undriven, and A0 is no longer defined within the horizon).
* ``own_thresholds``: the members of the ``thresholds`` experiment at N = 10 and 40, each
  threshold A*_r against the member's own averaged-potential threshold A_c,r =
  sqrt(2 omega0^2 / sum_i c_ri^2 omega_ri^-2), here with every c = 1
  (:func:`taichi_pend.compare_member_thresholds`).
* ``survival``: the Fig. 5a sweep with every member's fall step; S(t) = P(tau > t) of its cells
  (:func:`taichi_pend.survival_curve`), and the share of the members standing at tau_max / 2
  that fall before tau_max.
* ``spectra``: every member's threshold at N = 10 and 40 for other frequency laws and
  amplitude exponents (:data:`SPECTRA`), A0 against each law's general A_c and against the
  paper's uniform-law formula.
"""

from __future__ import annotations

import numpy as np

from .._analysis._amplitudes import combined_fingerprint, p_of_amplitude
from .._analysis._bootstrap import threshold_intervals
from .._analysis._member_thresholds import compare_member_thresholds, plot_member_thresholds
from .._analysis._plotting import VALUE_LABELS
from .._analysis._stats import wilson_interval
from .._analysis._survival_curves import plot_survival, survival_curve
from .._physics import critical_amplitude, omega0_squared
from .._scan._thresholds import thresholds, thresholds_fingerprint
from ._data import fig5_config
from ._fig5_thresholds import BRACKET, COARSE, N_BOOT
from ._figures import save_figure

__all__ = ["DAMPING", "SPECTRA", "damping_config", "damping_figure", "damping_report", "fingerprint",
           "own_config", "own_figure", "own_report", "spectra_config", "spectra_figure",
           "spectra_fingerprint", "spectra_report", "spectra_run", "survival_config", "survival_figure",
           "survival_report", "undriven_fall"]

#: Friction rates of the ``damping`` experiment, 1/s: (quick, full); the undriven pendulum falls
#: within tau_max = 10 s up to about 1.7 1/s (l = g, theta0 = 1 degree).
DAMPING = {True: (0.0, 0.5, 1.5), False: (0.0, 0.1, 0.2, 0.5, 1.0, 1.5)}
BEYOND_N = (10, 40)
#: (frequency_law, amplitude_exponent) of the ``spectra`` experiment: the paper's, the other
#: laws with a_i = A, and the uniform law with a_i growing and falling with omega_i.
SPECTRA = (("uniform", 0.0), ("log-uniform", 0.0), ("normal", 0.0), ("comb", 0.0), ("uniform", -2.0),
           ("uniform", 2.0))
#: S(t) is drawn for these A / A_c of the Fig. 5a sweep.
SURVIVAL_RATIOS = (0.8, 0.9, 1.0, 1.1, 1.2)


def fingerprint(cfg: dict) -> str:
    """Cache key of a ``tp.thresholds`` run of ``cfg``: the fingerprint it records."""
    return thresholds_fingerprint(**cfg)


def _search(quick: bool, model: str, runs: int) -> dict:
    return dict(omega_min=300.0, omega_max=600.0, n_sines=list(BEYOND_N), length=9.8, n_runs=runs, seed=5,
                model=model, bracket=list(BRACKET), coarse=COARSE)


# --- friction -----------------------------------------------------------------------------------

def damping_config(quick: bool, model: str) -> dict:
    """``tp.thresholds`` keywords: N = 10 and 40, l = g, the friction rates of :data:`DAMPING`."""
    return {**_search(quick, model, 20 if quick else 200), "damping": list(DAMPING[quick])}


def undriven_fall(omega0_sq: float, damping: float, theta0: float, bound: float = np.pi / 2) -> float:
    """Time (s) at which theta'' + gamma theta' = omega0^2 theta from (theta0, 0) reaches
    ``bound``: the exact linear solution theta0 (l+ e^{l- t} - l- e^{l+ t}) / (l+ - l-)."""
    from scipy.optimize import brentq

    disc = np.sqrt(damping**2 + 4 * omega0_sq)
    lp, lm = (-damping + disc) / 2, (-damping - disc) / 2

    def theta(t):
        return theta0 * (lp * np.exp(lm * t) - lm * np.exp(lp * t)) / (lp - lm) - bound

    hi = 1.0
    while theta(hi) < 0:
        hi *= 2
    return float(brentq(theta, 0.0, hi, xtol=1e-9))


def damping_analysis(ds):
    """The damping experiment's analysis, which its figure and report read: per (N, gamma), A0 / A_c
    with its bootstrap interval, p(A_c) with its Wilson interval, the undriven fall time."""
    n_boot = N_BOOT[int(ds.attrs["n_runs"]) < 1000]
    a0 = threshold_intervals(ds, n_boot=n_boot)
    a_c = ds.A_c  # the same for every gamma of one N
    rows = {}
    for n in ds.n_sines.values:
        sub_p = p_of_amplitude(ds.sel(n_sines=[n]), [float(a_c.sel(n_sines=n).values.reshape(-1)[0])])
        for damping in ds.damping.values:
            ac = float(a_c.sel(n_sines=n, damping=damping))
            cell = a0.sel(n_sines=n, damping=damping)
            pc = sub_p.sel(n_sines=n, damping=damping).isel(amplitude=0)
            omega0_sq = float(omega0_squared(ds.attrs["problem"], length=float(ds.length), g=float(ds.attrs["g"])))
            rows[(int(n), float(damping))] = dict(
                a0=float(cell.A0) / ac, low=float(cell.A0_low) / ac, high=float(cell.A0_high) / ac,
                p=float(pc.p), p_low=float(pc.p_low), p_high=float(pc.p_high),
                fall=undriven_fall(omega0_sq, float(damping), float(ds.attrs["theta0"])))
    return rows


def damping_figure(ds, out_dir, model, analysis=None):
    """A0 / A_c and p(A_c) against gamma (symmetric-log axis: gamma = 0 included)."""
    import matplotlib.pyplot as plt

    rows = damping_analysis(ds) if analysis is None else analysis
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    gammas = [float(g) for g in ds.damping.values]
    for n in ds.n_sines.values:
        r = [rows[(int(n), g)] for g in gammas]
        label = VALUE_LABELS["n_sines"].format(int(n))
        left.errorbar(gammas, [x["a0"] for x in r], yerr=[[x["a0"] - x["low"] for x in r],
                                                          [x["high"] - x["a0"] for x in r]],
                      marker="o", capsize=3, label=label)
        right.errorbar(gammas, [x["p"] for x in r], yerr=[[x["p"] - x["p_low"] for x in r],
                                                          [x["p_high"] - x["p"] for x in r]],
                       marker="o", capsize=3, label=label)
    for ax in (left, right):
        ax.set_xscale("symlog", linthresh=0.3)
        ax.set_xlabel(r"damping $\gamma$ (1/s)")
        ax.legend(fontsize="small")
    left.set_ylabel(r"$A_0 / A_c$ (median threshold)")
    right.set_ylabel(r"$p$ at $A = A_c$")
    right.set_ylim(-0.02, 1.02)
    fig.suptitle(rf"Friction: $\ddot\theta + \gamma\dot\theta = (\omega_0^2 - f)\,g(\theta)$ ({model} model, "
                 rf"$N_{{run}} = {int(ds.attrs['n_runs'])}$)")
    return save_figure(fig, out_dir, f"beyond-damping-{model}")


def damping_report(ds, model, analysis=None) -> str:
    rows = damping_analysis(ds) if analysis is None else analysis
    lines = ["| N | γ (1/s) | A0 / A_c | 95 % interval | p at A_c | 95 % interval | undriven fall (s) |",
             "|---|---|---|---|---|---|---|"]
    for (n, g), r in rows.items():
        lines.append(f"| {n} | {g:g} | {r['a0']:.3f} | {r['low']:.3f}–{r['high']:.3f} | {r['p']:.2f} | "
                     f"{r['p_low']:.2f}–{r['p_high']:.2f} | {r['fall']:.2f} |")
    gammas = sorted({g for _, g in rows})
    text = []
    for n in sorted({n for n, _ in rows}):
        a, b = rows[(n, gammas[0])], rows[(n, gammas[-1])]
        text.append(f"at N = {n} A0 / A_c goes from {a['a0']:.3f} ({a['low']:.3f}–{a['high']:.3f}) at γ = "
                    f"{gammas[0]:g} to {b['a0']:.3f} ({b['low']:.3f}–{b['high']:.3f}) at γ = {gammas[-1]:g} 1/s")
    first, last = rows[(min(n for n, _ in rows), gammas[0])], rows[(min(n for n, _ in rows), gammas[-1])]
    t_max = ds.attrs["n_steps"] * ds.attrs["dt"]
    return (f"Every member's threshold with friction γ at l = {float(ds.length):g} m; the averaged potential "
            "(Kapitza) does not see γ, so A_c is the same for all. Measured: " + "; ".join(text) + ". Undriven, "
            f"the pendulum falls after {first['fall']:.2f} s at γ = {gammas[0]:g} and {last['fall']:.2f} s at γ = "
            f"{gammas[-1]:g} 1/s (exact linear solution; τ_max = {t_max:g} s): friction slows every fall, so within "
            "the horizon members stand at lower amplitudes.\n\n" + "\n".join(lines))


# --- each member's own threshold ------------------------------------------------------------------

def own_config(quick: bool, model: str) -> dict:
    """``tp.thresholds`` keywords: the ``thresholds`` experiment's members at N = 10 and 40."""
    return _search(quick, model, 40 if quick else 1000)


def own_analysis(ds):
    """The own-threshold experiment's analysis: :func:`taichi_pend.compare_member_thresholds`."""
    return compare_member_thresholds(ds, n_boot=N_BOOT[int(ds.attrs["n_runs"]) < 1000])


def own_figure(ds, out_dir, model, analysis=None):
    """A*_r / A_c against A_c,r / A_c, one panel per N."""
    import matplotlib.pyplot as plt

    stats = own_analysis(ds) if analysis is None else analysis
    n_values = [int(n) for n in ds.n_sines.values]
    fig, axes = plt.subplots(1, len(n_values), figsize=(5 * len(n_values), 4.5), constrained_layout=True,
                             squeeze=False)
    for ax, n in zip(axes[0], n_values, strict=True):
        plot_member_thresholds(ds.sel(n_sines=[n]), ax)
        s = stats.sel(n_sines=n)
        ax.set_title(f"N = {n}: r = {float(s.correlation):.2f}, explained {float(s.explained):.2f}")
    fig.suptitle(rf"Each member's threshold against its own $A_{{c,r}}$ ({model} model, "
                 rf"$N_{{run}} = {int(ds.attrs['n_runs'])}$)")
    return save_figure(fig, out_dir, f"beyond-own-thresholds-{model}")


def own_report(ds, model, analysis=None) -> str:
    s = own_analysis(ds) if analysis is None else analysis
    lines = ["| N | members | r | r² | slope | explained | sd log A* | sd log(A*/A_c,r) |",
             "|---|---|---|---|---|---|---|---|"]

    def cell(row, k):
        return f"{float(row[k]):.2f} ({float(row[k + '_low']):.2f}–{float(row[k + '_high']):.2f})"

    for n in s.n_sines.values:
        row = s.sel(n_sines=n)
        lines.append(f"| {int(n)} | {int(row.n_inside)} | {cell(row, 'correlation')} | {cell(row, 'r_squared')} | "
                     f"{cell(row, 'slope')} | {cell(row, 'explained')} | {float(row.sd_log_A_star):.3f} | "
                     f"{float(row.sd_log_ratio):.3f} |")
    first = s.isel(n_sines=0)
    return (f"A_c,r = sqrt(2 ω0² / Σ ω_i⁻²) for each member's own frequencies; 95 % intervals from {s.attrs['n_boot']} "
            f"bootstrap replicates of the members. At N = {int(first.n_sines)} the member's own A_c,r explains "
            f"{cell(first, 'explained')} of the variance of log A* (r² = {cell(first, 'r_squared')}); the rest is "
            "the phases' and what the averaging leaves out.\n\n" + "\n".join(lines))


# --- survival over time --------------------------------------------------------------------------

def survival_config(quick: bool, model: str) -> dict:
    """The Fig. 5a sweep's keywords, with every member's fall step kept."""
    return {**fig5_config(quick, model), "keep_tau": True}


def survival_analysis(ds) -> dict:
    """The survival experiment's analysis, which its figure and report read: ``"curves"``, S(t)
    of the cells at A / A_c in SURVIVAL_RATIOS; per cell, ``"standing"`` (members standing at
    tau_max / 2) and ``"late"`` (how many of them fall before tau_max)."""
    t_max = ds.attrs["n_steps"] * ds.attrs["dt"]
    half = survival_curve(ds, times=[0.5 * t_max, t_max])
    at_half = half.n_standing.isel(time=0)
    ratios = [r for r in SURVIVAL_RATIOS if np.any(np.isclose(ds.amplitude_ratio.values, r))]
    return {"curves": survival_curve(ds.sel(amplitude_ratio=ratios, method="nearest")), "standing": at_half,
            "late": at_half - half.n_standing.isel(time=1)}


def survival_figure(ds, out_dir, model, analysis=None):
    """S(t) of the cells at A / A_c in SURVIVAL_RATIOS, a panel per N (three of them)."""
    import matplotlib.pyplot as plt

    n_values = [int(n) for n in ds.n_sines.values]
    shown_n = sorted({n_values[0], n_values[len(n_values) // 2], n_values[-1]})
    curves = (survival_analysis(ds) if analysis is None else analysis)["curves"]
    fig, axes = plt.subplots(1, len(shown_n), figsize=(4.6 * len(shown_n), 4.2), constrained_layout=True,
                             squeeze=False, sharey=True)
    for ax, n in zip(axes[0], shown_n, strict=True):
        plot_survival(curves.sel(n_sines=n), ax, dim="amplitude_ratio")
        ax.set_title(f"N = {n}")
    fig.suptitle(rf"Survival over time, $S(t) = P(\tau > t)$, of the Fig. 5a cells ({model} model, "
                 rf"$N_{{run}} = {int(ds.attrs['n_runs'])}$; bands: 95 % Wilson)")
    return save_figure(fig, out_dir, f"beyond-survival-{model}")


def survival_report(ds, model, analysis=None) -> str:
    analysis = survival_analysis(ds) if analysis is None else analysis
    standing, late = analysis["standing"], analysis["late"]
    t_max = ds.attrs["n_steps"] * ds.attrs["dt"]
    lines = [f"| N | A / A_c | p({t_max / 2:g} s) | p({t_max:g} s) | of those standing at {t_max / 2:g} s, fall by "
             f"{t_max:g} s | 95 % interval |", "|---|---|---|---|---|---|"]
    runs = int(ds.attrs["n_runs"])
    pooled = {}
    for n in ds.n_sines.values:
        for r in SURVIVAL_RATIOS:
            cell = dict(n_sines=n, amplitude_ratio=r)
            s_half, f_late = int(standing.sel(cell, method="nearest")), int(late.sel(cell, method="nearest"))
            low, high = wilson_interval(f_late, max(s_half, 1))
            lines.append(f"| {int(n)} | {r:g} | {s_half / runs:.2f} | {(s_half - f_late) / runs:.2f} | "
                         f"{f_late / max(s_half, 1):.3f} | {float(low):.3f}–{float(high):.3f} |")
            pooled.setdefault(r, [0, 0])
            pooled[r][0] += s_half
            pooled[r][1] += f_late
    text = []
    for r in (SURVIVAL_RATIOS[0], 1.0, SURVIVAL_RATIOS[-1]):
        s_all, f_all = pooled[r]
        low, high = wilson_interval(f_all, max(s_all, 1))
        text.append(f"at A = {r:g} A_c {f_all} of {s_all} ({f_all / max(s_all, 1):.3f}, 95 % interval "
                    f"{float(low):.3f}–{float(high):.3f})")
    return (f"S(t) from every member's fall step: S at any horizon t ≤ {t_max:g} s is the p of a scan run to t. "
            f"Of the members standing at {t_max / 2:g} s (all N), those falling before {t_max:g} s: "
            + "; ".join(text) + ".\n\n" + "\n".join(lines))


# --- other spectra -----------------------------------------------------------------------------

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
    lines = ["| spectrum | N | A0 / A_c (the law's) | 95 % interval | paper's A_c / the law's |",
             "|---|---|---|---|---|"]
    for (spectrum, n), r in rows.items():
        lines.append(f"| {spectrum} | {n} | {r['a0']:.3f} | {r['low']:.3f}–{r['high']:.3f} | {r['paper']:.3f} |")
    ratios = [r["a0"] for r in rows.values() if np.isfinite(r["a0"])]
    spread = [r["paper"] for r in rows.values()]
    return ("a_i = A (ω_i / sqrt(ω_min ω_max))^α; the general A_c = sqrt(2 ω0² / (N ⟨c² ω⁻²⟩)) of each law. "
            f"Measured: A0 / A_c lies in {min(ratios):.3f}–{max(ratios):.3f} over the spectra and N, where the "
            f"paper's uniform-law formula would be off by a factor {min(spread):.2f}–{max(spread):.2f}.\n\n"
            + "\n".join(lines))

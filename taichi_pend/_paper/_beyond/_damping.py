"""Friction: every member's threshold with damping gamma, A0 / A_c and p(A_c) against gamma,
beside the undriven fall time, the averaged equation's prediction and the threshold without a
horizon (``taichi-pend reproduce --only damping``)."""

from __future__ import annotations

import numpy as np

from ..._analysis._amplitudes import p_of_amplitude
from ..._analysis._bootstrap import threshold_intervals
from ..._analysis._plotting import VALUE_LABELS
from ..._physics import omega0_squared
from ..._analysis._amplitudes import combined_fingerprint
from ..._scan._predicted import predict_thresholds
from ..._scan._thresholds import thresholds, thresholds_fingerprint
from .._fig5_thresholds import N_BOOT
from .._figures import save_figure
from .._tables import markdown_table
from ._common import DT, FREE_BRACKET, FREE_COARSE, search

__all__ = ["DAMPING", "DECAY_RUN", "damping_analysis", "damping_config", "damping_figure", "damping_fingerprint",
           "damping_report", "damping_run", "undriven_fall"]

#: Friction rates of the ``damping`` experiment, 1/s: (quick, full); the undriven pendulum falls
#: within tau_max = 10 s up to about 1.7 1/s (l = g, theta0 = 1 degree).
DAMPING = {True: (0.0, 0.5, 1.5), False: (0.0, 0.1, 0.2, 0.5, 1.0, 1.5)}
#: Length (s) of the exponent runs of the search without a horizon (``criterion="decay"``): quick
#: and full.  The late exponent settles within a few 1/gamma, so the search takes the friction
#: rates with gamma T / 2 >= DECAY_SETTLED only.
DECAY_RUN = {True: 10.0, False: 20.0}
DECAY_SETTLED = 2.5


def damping_config(quick: bool, model: str) -> dict:
    """``{"horizon": tp.thresholds keywords}``: N = 10 and 40, l = g, the friction rates of
    :data:`DAMPING`; ``"decay"``: the same members searched without a horizon (the linearised
    equation's, whatever ``model``) over runs of :data:`DECAY_RUN`, at the rates that settle."""
    horizon = {**search(quick, model, 20 if quick else 200), "damping": list(DAMPING[quick])}
    settled = [g for g in DAMPING[quick] if g * DECAY_RUN[quick] / 2 >= DECAY_SETTLED]
    decay = dict(horizon, model="linear", damping=settled, criterion="decay",
                 n_steps=int(round(DECAY_RUN[quick] / DT)), dt=DT, bracket=list(FREE_BRACKET), coarse=FREE_COARSE)
    return {"horizon": horizon, "decay": decay}


def damping_fingerprint(cfg: dict) -> str:
    """The combination of both searches' fingerprints."""
    return combined_fingerprint([thresholds_fingerprint(**cfg["horizon"]), thresholds_fingerprint(**cfg["decay"])])


def damping_run(horizon, decay, progress=None):
    """The search to the horizon, with the search without a horizon of the same members beside it
    (``A_star_decay``, ``A0_decay``, ``bracket_status_decay``; NaN at the rates it leaves out)."""
    measured = thresholds(**horizon, progress=progress)
    free = thresholds(**decay, progress=progress).reindex(damping=measured.damping)
    out = measured.assign(A_star_decay=free.A_star, A0_decay=free.A0, bracket_status_decay=free.bracket_status)
    out.attrs["horizon_fingerprint"] = measured.attrs["config_fingerprint"]  # the search to the horizon's own
    out.attrs["config_fingerprint"] = combined_fingerprint([measured.attrs["config_fingerprint"],
                                                            free.attrs["config_fingerprint"]])
    out.attrs["decay_run"] = float(decay["n_steps"] * decay["dt"])
    out.attrs["decay_damping"] = np.asarray(decay["damping"], dtype=float)  # the rates it searched
    return out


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
    with its bootstrap interval and as the averaged equation predicts it (``tp.predict_thresholds``),
    p(A_c) with its Wilson interval, the undriven fall time, and the threshold without a horizon
    (``free``: A0_decay / A_c; NaN at gamma = 0) with its bootstrap interval."""
    n_boot = N_BOOT[int(ds.attrs["n_runs"]) < 1000]
    horizon = ds.drop_vars([v for v in ds.data_vars if str(v).endswith("_decay")])
    horizon.attrs["config_fingerprint"] = ds.attrs["horizon_fingerprint"]
    a0 = threshold_intervals(horizon, n_boot=n_boot)
    predicted = predict_thresholds(horizon).A0
    damped = ds.sel(damping=np.atleast_1d(ds.attrs["decay_damping"]))
    free = threshold_intervals(damped[["A_star_decay"]].rename(A_star_decay="A_star").assign(
        bracket_status=damped.bracket_status_decay.astype(int)), n_boot=n_boot)
    a_c = ds.A_c  # the same for every gamma of one N
    rows = {}
    for n in ds.n_sines.values:
        sub_p = p_of_amplitude(horizon.sel(n_sines=[n]), [float(a_c.sel(n_sines=n).values.reshape(-1)[0])])
        for damping in ds.damping.values:
            ac = float(a_c.sel(n_sines=n, damping=damping))
            cell = a0.sel(n_sines=n, damping=damping)
            pc = sub_p.sel(n_sines=n, damping=damping).isel(amplitude=0)
            omega0_sq = float(omega0_squared(ds.attrs["problem"], length=float(ds.length), g=float(ds.attrs["g"])))
            decay = free.sel(n_sines=n, damping=damping) if damping in free.damping else None
            rows[(int(n), float(damping))] = dict(
                a0=float(cell.A0) / ac, low=float(cell.A0_low) / ac, high=float(cell.A0_high) / ac,
                free=np.nan if decay is None else float(decay.A0) / ac,
                free_low=np.nan if decay is None else float(decay.A0_low) / ac,
                free_high=np.nan if decay is None else float(decay.A0_high) / ac,
                predicted=float(predicted.sel(n_sines=n, damping=damping)) / ac,
                p=float(pc.p), p_low=float(pc.p_low), p_high=float(pc.p_high),
                fall=undriven_fall(omega0_sq, float(damping), float(ds.attrs["theta0"])))
    return rows


def damping_figure(ds, out_dir, model, analysis=None):
    """A0 / A_c (to the horizon, predicted, and without a horizon) and p(A_c) against gamma
    (symmetric-log axis: gamma = 0 included)."""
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
        color = left.lines[-1].get_color()
        left.plot(gammas, [x["predicted"] for x in r], "x", color=color, label=f"predicted, {label}")
        damped = [(g, x) for g, x in zip(gammas, r, strict=True) if np.isfinite(x["free"])]
        if damped:
            free = np.array([x["free"] for _, x in damped])
            left.errorbar([g for g, _ in damped], free, yerr=[free - [x["free_low"] for _, x in damped],
                                                              [x["free_high"] for _, x in damped] - free],
                          fmt="s--", mfc="none", color=color, capsize=3, label=f"without a horizon, {label}")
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
    table = markdown_table(
        ("N", "γ (1/s)", "A0 / A_c", "95 % interval", "predicted A0 / A_c", "without a horizon", "95 % interval",
         "p at A_c", "95 % interval", "undriven fall (s)"),
        [(n, f"{g:g}", f"{r['a0']:.3f}", f"{r['low']:.3f}–{r['high']:.3f}", f"{r['predicted']:.3f}",
          *((f"{r['free']:.3f}", f"{r['free_low']:.3f}–{r['free_high']:.3f}") if np.isfinite(r["free"])
            else ("–", "–")),
          f"{r['p']:.2f}", f"{r['p_low']:.2f}–{r['p_high']:.2f}", f"{r['fall']:.2f}") for (n, g), r in rows.items()])
    held = sum(r["low"] <= r["predicted"] <= r["high"] for r in rows.values())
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
            "the horizon members stand at lower amplitudes. The averaged equation of each member's slow part, "
            "from the start its micromotion gives it (`tp.predict_thresholds`: friction, horizon and phases, no "
            f"fit), puts A0 inside the measured interval in {held} of {len(rows)} cells: friction moves A0 "
            "through the horizon, not through the averaged potential. " + _without_horizon(rows, ds) + "\n\n" + table)


def _without_horizon(rows, ds) -> str:
    """What the search without a horizon (criterion "decay") says beside the finite horizon's."""
    settled = sorted(float(g) for g in np.atleast_1d(ds.attrs["decay_damping"]))
    free = {k: r for k, r in rows.items() if k[1] in settled and np.isfinite(r["free"])}
    if not free:
        return ""
    left = sorted({g for _, g in rows if g > 0} - set(settled))
    low, high = min(r["free"] for r in free.values()), max(r["free"] for r in free.values())
    drop = max(r["free"] - r["a0"] for r in free.values())
    holds = sum(r["free_low"] <= 1.0 <= r["free_high"] for r in free.values())
    return (f"Without a horizon (`criterion=\"decay\"`: the member's state shrinks over the second half of a "
            f"{float(ds.attrs['decay_run']):g} s exponent run of the linearised equation), the damped members' A0 "
            f"lies at {low:.3f} to {high:.3f} A_c over γ = {', '.join(f'{g:g}' for g in settled)} 1/s (A_c inside "
            f"its 95 % interval in {holds} of {len(free)} cells), while to the horizon it lies up to {drop:.3f} A_c "
            "lower: what moves A0 with γ is the horizon, through the slower falls, not the upright position's "
            "stability." + (f" At γ = {', '.join(f'{g:g}' for g in left)} 1/s a run of that length does not "
                            f"settle the late exponent (γ T / 2 < {DECAY_SETTLED:g}): left out." if left else ""))


r"""Stability without a horizon: each member's Lyapunov exponent and rotation number against A,
beside the averaged equation's, and the thresholds of the three criteria without a horizon over
the run's length (``taichi-pend reproduce --only exponents``, in the group ``theory``).

The members are those of the other experiments beyond the paper (l = g, omega in [300, 600]
rad/s, N = 10 and 40, drawn from the same seed).  ``tp.lyapunov`` of each at A = r A_c,r, r from
0.5 to 2, gives lambda_T and Omega against the averaged equation's kappa = omega0 sqrt(1 - r^2)
and omega0 sqrt(r^2 - 1).  ``tp.thresholds`` with ``criterion="rotation"`` (the slow part
oscillates) and ``"exponent"`` (lambda_T below its tolerance) over runs of 10 to 80 s, and with
friction ``"decay"`` (the late exponent below zero; more members a cell, :data:`DECAY_SEARCHES`)
over runs of 10 to 40 s, says how far each threshold is from a number that does not move with
the run.  The linearised equation
is the same for both models: the experiment runs the linear one whatever ``model``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..._analysis._amplitudes import combined_fingerprint
from ..._analysis._bootstrap import threshold_intervals
from ..._config import Grid, Numerics, Search
from ..._engine import exponent_tolerance, lyapunov
from ..._scan._thresholds import (
    member_draw_sums,
    members_critical_amplitudes,
    search_plan,
    thresholds,
    thresholds_fingerprint,
)
from .._fig5_thresholds import N_BOOT
from .._figures import save_figure
from .._tables import markdown_table
from ._common import DT, FREE_BRACKET, FREE_COARSE, search

__all__ = ["EXPONENTS", "exponents_analysis", "exponents_config", "exponents_figure", "exponents_fingerprint",
           "exponents_report", "exponents_run"]

#: (run lengths T of the searches in s, friction rates gamma in 1/s, members per search cell,
#: members of the curves, amplitude ratios of the curves, T of the curves in s): quick and full
EXPONENTS = {True: ((5.0, 10.0), (0.0,), 16, 6, 9, 5.0),
             False: ((10.0, 20.0, 40.0, 80.0), (0.0, 0.5), 200, 40, 31, 40.0)}
#: The "decay" searches (damped members only): (run lengths T in s, friction rates gamma > 0 in
#: 1/s, members per cell), quick and full; more members than the others', so that the median of
#: their thresholds is known to a fraction of the half per cent it is to move by at most
DECAY_SEARCHES = {True: ((10.0, 20.0), (0.5,), 16), False: ((10.0, 20.0, 40.0), (0.5, 1.5), 1000)}
CRITERIA = ("rotation", "exponent", "decay")
#: Prefix of the decay searches' names in the experiment's dataset (their own run and damping)
DECAY = "decay_"


def exponents_config(quick: bool, model: str) -> dict:
    """``{"parts": [tp.thresholds keywords per (criterion, T)] of "rotation" and "exponent",
    "decay": those of "decay", "curves": the curves' members}``."""
    horizons, rates, runs, curve_runs, n_ratios, curve_t = EXPONENTS[quick]
    base = {**search(quick, "linear", runs), "damping": list(rates), "dt": DT, "bracket": list(FREE_BRACKET),
            "coarse": FREE_COARSE}
    parts = [dict(base, n_steps=int(round(t / DT)), criterion=c) for c in CRITERIA[:2] for t in horizons]
    decay_horizons, decay_rates, decay_runs = DECAY_SEARCHES[quick]
    decay = [dict(base, n_runs=decay_runs, damping=list(decay_rates), n_steps=int(round(t / DT)), criterion="decay")
             for t in decay_horizons]
    curves = {**search(quick, "linear", curve_runs), "n_steps": int(round(curve_t / DT)), "dt": DT,
              "ratios": [float(r) for r in np.linspace(0.5, 2.0, n_ratios)]}
    for key in ("bracket", "coarse", "model"):
        curves.pop(key)
    return {"parts": parts, "decay": decay, "curves": curves}


def exponents_fingerprint(cfg: dict) -> str:
    """The combination of each search's fingerprint and of the curves' keywords."""
    curves = dict(cfg["curves"])
    return combined_fingerprint([*(thresholds_fingerprint(**part) for part in [*cfg["parts"], *cfg["decay"]]),
                                 repr(sorted(curves.items()))])


def _curves(curves: dict):
    """lambda_T, Omega and the crossings of each member of ``curves`` at A = r A_c,r for every
    ratio r, as a dataset over (n_sines, member, ratio), with each member's A_c_member."""
    import xarray as xr

    cfg = dict(curves)
    ratios, n_steps, dt = np.asarray(cfg.pop("ratios")), cfg.pop("n_steps"), cfg.pop("dt")
    numerics = Numerics(n_steps=n_steps, dt=dt)
    plan = search_plan(Grid(**cfg), numerics, Search(bracket=(0.0, float(ratios.max()))))
    draws = member_draw_sums(plan, lambda omega, phi, weights: (omega, phi))
    a_c_member = members_critical_amplitudes(plan)  # (cells, runs)
    omega0_sq = plan.cells["omega0_sq"]
    out = {name: [] for name in ("lyapunov", "rotation", "crossings")}
    for c, (omega, phi) in enumerate(draws):
        m = omega.shape[0]
        amplitude = (a_c_member[c][:, None] * ratios[None, :]).reshape(-1)
        run = lyapunov(np.repeat(omega, ratios.size, axis=0), np.repeat(phi, ratios.size, axis=0), amplitude,
                       float(omega0_sq[c]), numerics=numerics)
        for name in out:
            out[name].append(getattr(run, name).reshape(m, ratios.size))
    dims = ("n_sines", "member", "ratio")
    return xr.Dataset({name: (dims, np.stack(v)) for name, v in out.items()} |
                      {"A_c_member_curves": (("n_sines", "member"), a_c_member)},
                      coords={"n_sines": np.asarray(cfg["n_sines"]), "ratio": ratios},
                      attrs={"curves_horizon": n_steps * dt, "curves_omega0_sq": float(omega0_sq[0])})


def _joined(runs, parts):
    """Searches joined along ``part``, with coordinates ``horizon`` (s) and ``criterion``."""
    import xarray as xr

    out = xr.concat(runs, dim="part", combine_attrs="drop_conflicts")
    return out.assign_coords(horizon=("part", [p["n_steps"] * p["dt"] for p in parts]),
                             criterion=("part", [p["criterion"] for p in parts]))


def _names(ds):
    return {str(name) for name in [*ds.data_vars, *ds.coords, *ds.dims]}


def exponents_run(parts, decay, curves, progress=None):
    """The searches of ``parts`` joined along ``part`` (coordinates ``horizon`` in s and
    ``criterion``), those of ``decay`` beside them with every name but ``n_sines`` prefixed
    ``decay_`` (their own members and friction rates), and the curves' variables (:func:`_curves`)."""
    out = _joined([thresholds(**part, progress=progress) for part in parts], parts)
    damped = _joined([thresholds(**part, progress=progress) for part in decay], decay)
    damped = damped.rename({name: DECAY + name for name in _names(damped) if name != "n_sines"})
    extra = _curves(curves)
    damped.attrs = {}  # the searches' attributes are those of ``parts``, but for decay_n_runs
    out = out.merge(damped, combine_attrs="drop_conflicts")
    out = out.merge(extra).assign_attrs(extra.attrs)
    out.attrs["decay_n_runs"] = int(decay[0]["n_runs"])
    # the cache key reproduce compares: the searches' fingerprints and the curves' keywords
    out.attrs["config_fingerprint"] = exponents_fingerprint({"parts": parts, "decay": decay, "curves": curves})
    return out


def _search_rows(ds, n_runs: int) -> dict:
    """{(criterion, T, N, gamma): A0 / A_c with its interval, the median A* / A_c,r, the members
    above the bracket and each member's A*} of the searches joined along ``part`` in ``ds``."""
    a0 = threshold_intervals(ds, n_boot=N_BOOT[n_runs < 1000])
    rows = {}
    for k in range(ds.sizes["part"]):
        crit, horizon = str(ds.criterion.values[k]), float(ds.horizon.values[k])
        for n in ds.n_sines.values:
            for damping in ds.damping.values:
                at = dict(part=k, n_sines=n, damping=damping)
                ac = float(ds.A_c.sel(n_sines=n, damping=damping).isel(part=k))
                cell = a0.isel(part=k).sel(n_sines=n, damping=damping)
                own = (ds.A_star.sel(**at) / ds.A_c_member.sel(**at)).values
                rows[(crit, horizon, int(n), float(damping))] = dict(
                    a0=float(cell.A0) / ac, low=float(cell.A0_low) / ac, high=float(cell.A0_high) / ac,
                    own=float(np.nanmedian(own)) if np.isfinite(own).any() else math.nan,
                    above=int((ds.bracket_status.sel(**at) == 1).sum()), runs=int(own.size),
                    stars=ds.A_star.sel(**at).values)
    return rows


def exponents_analysis(ds):
    """``{"thresholds": {(criterion, T, N, gamma): A0 / A_c, its interval, the median A* / A_c,r
    and the members' median move of A* from the run of T / 2}, "curves": per N the members'
    median lambda_T / omega0 and Omega / omega0 over r}``."""
    curve_vars = [v for v in ds.data_vars if "member" in ds[v].dims]
    searches = ds.drop_vars(curve_vars + [v for v in _names(ds) if v.startswith(DECAY) and v in ds.data_vars])
    searches = searches.drop_dims([d for d in searches.dims if str(d).startswith(DECAY)])
    rows = _search_rows(searches, int(ds.attrs["n_runs"]))
    damped = ds[[v for v in ds.data_vars if str(v).startswith(DECAY)]]
    damped = damped.drop_vars([c for c in damped.coords if not str(c).startswith(DECAY) and c != "n_sines"])
    damped = damped.rename({name: name[len(DECAY):] for name in _names(damped) if name.startswith(DECAY)})
    rows.update(_search_rows(damped, int(ds.attrs["decay_n_runs"])))
    for key, r in rows.items():  # each member's move from the run of half the length
        before = rows.get((key[0], key[1] / 2, *key[2:]))
        ratio = r["stars"] / before["stars"] if before else np.array([math.nan])
        r["member_move"] = float(np.median(ratio[np.isfinite(ratio)]) - 1) if np.isfinite(ratio).any() else math.nan
    omega0 = math.sqrt(float(ds.attrs["curves_omega0_sq"]))
    horizon = float(ds.attrs["curves_horizon"])
    curves = {}
    for n in ds.n_sines.values:
        lam = ds.lyapunov.sel(n_sines=n).values / omega0
        rot = ds.rotation.sel(n_sines=n).values / omega0
        with warnings.catch_warnings():  # a ratio where no member oscillates: NaN, as it should
            warnings.simplefilter("ignore", RuntimeWarning)
            rot_median = np.nanmedian(rot, axis=0)
        curves[int(n)] = dict(ratio=ds.ratio.values, lam=lam, rot=rot, lam_median=np.median(lam, axis=0),
                              rot_median=rot_median,
                              tolerance=float(exponent_tolerance(omega0**2, horizon)) / omega0)
    return {"thresholds": rows, "curves": curves}


def _curves_panels(axes, curves, horizon):
    for (n, c), (top, bottom) in zip(sorted(curves.items()), axes.T, strict=True):
        r = c["ratio"]
        fine = np.linspace(r.min(), r.max(), 200)
        top.plot(r, c["lam"].T, color="0.7", lw=0.6)
        top.plot(r, c["lam_median"], "k-", lw=1.8, label="median of the members")
        top.plot(fine, np.sqrt(np.clip(1 - fine**2, 0, None)), "C3--", label=r"averaged: $\sqrt{1 - r^2}$")
        top.axhline(c["tolerance"], color="C0", ls=":", label="tolerance of a run")
        top.set_title(rf"$N = {n}$: $\lambda_T/\omega_0$, $T = {horizon:g}$ s", fontsize=10)
        bottom.plot(r, c["rot"].T, color="0.7", lw=0.6)
        bottom.plot(r, c["rot_median"], "k-", lw=1.8, label="median of the members")
        bottom.plot(fine, np.sqrt(np.clip(fine**2 - 1, 0, None)), "C3--", label=r"averaged: $\sqrt{r^2 - 1}$")
        bottom.set_title(rf"$N = {n}$: $\Omega/\omega_0$", fontsize=10)
        bottom.set_xlabel(r"$r = A / A_{c,r}$")
        for ax in (top, bottom):
            ax.legend(fontsize="x-small")


def exponents_figure(ds, out_dir, model, analysis=None):
    """Two figures, named for the linear equation whatever ``model`` (the one they integrate):
    lambda_T / omega0 and Omega / omega0 of every member against r = A / A_c,r with the averaged
    curves; A0 / A_c of the three criteria against the run's length T."""
    import matplotlib.pyplot as plt

    result = exponents_analysis(ds) if analysis is None else analysis
    curves, rows = result["curves"], result["thresholds"]
    fig, axes = plt.subplots(2, len(curves), figsize=(5 * len(curves), 7), constrained_layout=True, squeeze=False)
    _curves_panels(axes, curves, float(ds.attrs["curves_horizon"]))
    fig.suptitle(f"Each member's exponent and rotation number (grey), {ds.sizes['member']} members per N, "
                 "against the averaged equation", fontsize=10)
    paths = save_figure(fig, out_dir, "theory-exponents-linear")
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    keys = sorted({k[2:] for k in rows})
    for j, (n, damping) in enumerate(keys):
        for crit, style in zip(CRITERIA, ("o-", "s--", "^:"), strict=True):
            pick = sorted((k[1], r) for k, r in rows.items() if k[0] == crit and k[2:] == (n, damping))
            if not pick:
                continue
            t = [p[0] for p in pick]
            a = np.array([p[1]["a0"] for p in pick])
            err = [a - [p[1]["low"] for p in pick], [p[1]["high"] for p in pick] - a]
            ax.errorbar(t, a, yerr=err, fmt=style, color=f"C{j}", capsize=3,
                        label=f"{crit}, N = {n}, γ = {damping:g} 1/s")
    ax.set_xscale("log", base=2)
    ax.set_xticks(sorted({k[1] for k in rows}), [f"{t:g}" for t in sorted({k[1] for k in rows})])
    ax.set_xlabel("length of the run T (s)")
    ax.set_ylabel(r"$A_0 / A_c$ without a horizon")
    ax.legend(fontsize="x-small")
    ax.set_title("The thresholds without a horizon against the run's length (95 % intervals)", fontsize=10)
    return paths + save_figure(fig, out_dir, "theory-stability-linear")


def exponents_report(ds, model, analysis=None) -> str:
    result = exponents_analysis(ds) if analysis is None else analysis
    rows, curves = result["thresholds"], result["curves"]
    lines, moves = [], []
    for key in sorted(rows):
        crit, t, n, damping = key
        r = rows[key]
        before = rows.get((crit, t / 2, n, damping))
        move = f"{100 * (r['a0'] / before['a0'] - 1):+.1f} %" if before else "–"
        if before:
            moves.append(abs(r["a0"] / before["a0"] - 1))
        member = f"{100 * r['member_move']:+.2f} %" if np.isfinite(r["member_move"]) else "–"
        lines.append((crit, f"{t:g}", n, f"{damping:g}", f"{r['a0']:.3f}", f"{r['low']:.3f}–{r['high']:.3f}",
                      f"{r['own']:.3f}", move, member, f"{r['above']} of {r['runs']}"))
    omega0 = math.sqrt(float(ds.attrs["curves_omega0_sq"]))
    parts = []
    for n, c in sorted(curves.items()):
        above = c["ratio"] >= 1.2
        lam = c["lam"][:, above]
        share = float(np.mean(lam > c["tolerance"]))
        parts.append(f"N = {n}: above 1.2 A_c,r the members' median λ_T is {np.median(lam) * omega0:.3f} 1/s "
                     f"({100 * share:.0f} % of member-amplitudes above the tolerance "
                     f"{c['tolerance'] * omega0:.3f} 1/s)")
    text = ("Each member's λ_T and Ω from `tp.lyapunov` at A = r A_c,r over "
            f"{float(ds.attrs['curves_horizon']):g} s, against the averaged equation: " + "; ".join(parts) + ". "
            "The searches without a horizon (`tp.thresholds(criterion=...)`, "
            f"{int(ds.attrs['n_runs'])} members per cell, {int(ds.attrs['decay_n_runs'])} for 'decay'): 'rotation' is "
            "the upper edge of the amplitudes where the "
            "slow part does not oscillate, 'exponent' that of λ_T above its tolerance, 'decay' (γ > 0 only) that of a "
            "state that does not shrink over the run's second half.")
    if moves:
        text += f" Between consecutive run lengths A0 moves by {100 * min(moves):.1f} to {100 * max(moves):.1f} %."
    for crit in CRITERIA:
        doubled = [(k, r) for k, r in rows.items() if k[0] == crit and (crit, k[1] / 2, *k[2:]) in rows]
        if doubled:
            a0_moves = [abs(r["a0"] / rows[(crit, k[1] / 2, *k[2:])]["a0"] - 1) for k, r in doubled]
            member = [abs(r["member_move"]) for _, r in doubled if np.isfinite(r["member_move"])]
            text += (f" '{crit}': A0 moves by at most {100 * max(a0_moves):.1f} % when the run doubles, the "
                     f"members' own thresholds by {100 * max(member):.2f} % at most (median over the members).")
    text += "\n\n![thresholds without a horizon against the run's length](theory-stability-linear.png)"
    columns = ("criterion", "T (s)", "N", "γ (1/s)", "A0 / A_c", "95 % interval", "median A* / A_c,r", "move from T/2",
               "members' median move", "above the bracket")
    return text + "\n\n" + markdown_table(columns, lines)


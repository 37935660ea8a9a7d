"""The paper's Fig. 5a: survival probability against the amplitude A for N = 10 and 40 at
omega in [300, 600] rad/s, l = g, with the paper's Boltzmann fits.

    python scripts/fig5a.py [--quick] [--model nonlinear] [--out fig5a.png]

The keywords of ``tp.scan`` are those of ``taichi-pend reproduce --only fig5a`` (the same
config fingerprint, so the same data); change them to draw a variant, e.g. ``n_runs=400``.
"""

import argparse

import matplotlib.pyplot as plt

import taichi_pend as tp

plt.switch_backend("agg")  # files only, no window


def main(argv=None):
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--quick", action="store_true", help="A in steps of 0.1 A_c, 20 runs, in seconds")
    parser.add_argument("--model", choices=("linear", "nonlinear"), default="linear")
    parser.add_argument("--out", default="fig5a.png")
    args = parser.parse_args(argv)

    ds = tp.scan(**tp.experiment_config("fig5a", quick=args.quick, model=args.model)).sel(n_sines=[10, 40])

    fits = {int(n): tp.fit_boltzmann(ds.A.sel(n_sines=n), ds.p.sel(n_sines=n), n_runs=ds.attrs["n_runs"])
            for n in ds.n_sines.values}
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    tp.plot_p_vs_amplitude(ds, ax, fits=fits)
    ax.legend(fontsize=8)
    ax.set_title(rf"Fig. 5a: $\omega \in [300, 600]$, $l = g$, Boltzmann fits ({args.model} model)")
    fig.savefig(args.out, dpi=130)
    return ds


if __name__ == "__main__":
    main()

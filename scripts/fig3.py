"""The paper's Fig. 3: the mean survival time <tau>/tau_max against omega_min / omega_max for
A = A_c - epsilon, epsilon = 0, 2, 10 1/s^2, N = 100.

    python scripts/fig3.py [--quick] [--model nonlinear] [--out fig3.png]

The keywords of ``tp.scan`` are those of ``taichi-pend reproduce --only fig3`` (the same
config fingerprint, so the same data); change them to draw a variant, e.g. ``epsilon=[0, 5, 20]``.
"""

import argparse

import matplotlib.pyplot as plt

import taichi_pend as tp

plt.switch_backend("agg")  # files only, no window


def main(argv=None):
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--quick", action="store_true", help="5 x 5 cells of 20 runs, in seconds")
    parser.add_argument("--model", choices=("linear", "nonlinear"), default="linear")
    parser.add_argument("--out", default="fig3.png")
    args = parser.parse_args(argv)

    ds = tp.scan(**tp.experiment_config("fig3", quick=args.quick, model=args.model))

    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    tp.plot_vs_ratio(ds, ax, var="mean_tau", dim="epsilon")
    ax.legend()
    ax.set_title(rf"Fig. 3: $A = A_c - \varepsilon$, $N = 100$ ({args.model} model)")
    fig.savefig(args.out, dpi=130)
    return ds


if __name__ == "__main__":
    main()

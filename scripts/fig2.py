"""The paper's Fig. 2: the survival probability of every cell of Fig. 1 against omega_min / omega_max,
one set of points per N.

    python scripts/fig2.py [--quick] [--model nonlinear] [--out fig2.png]

The keywords of ``tp.scan`` are those of ``taichi-pend reproduce --only fig2`` (the same
config fingerprint, so the same data); change them to draw a variant, e.g. ``n_sines=[100]``.
"""

import argparse

import matplotlib.pyplot as plt

import taichi_pend as tp

plt.switch_backend("agg")  # files only, no window


def main(argv=None):
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--quick", action="store_true", help="5 x 5 cells of 20 runs, in seconds")
    parser.add_argument("--model", choices=("linear", "nonlinear"), default="linear")
    parser.add_argument("--out", default="fig2.png")
    args = parser.parse_args(argv)

    ds = tp.scan(**tp.experiment_config("fig2", quick=args.quick, model=args.model))  # Fig. 1's scan

    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    tp.plot_vs_ratio(ds, ax, var="p", dim="n_sines")
    ax.legend()
    ax.set_title(f"Fig. 2 ({args.model} model)")
    fig.savefig(args.out, dpi=130)
    return ds


if __name__ == "__main__":
    main()

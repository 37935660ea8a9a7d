"""The paper's Fig. 5b: the survival curves p(A) of N = 10 ... 100 collapse onto one when drawn
against N^(1/2) A.

    python scripts/fig5b.py [--quick] [--model nonlinear] [--out fig5b.png]

The keywords of ``tp.scan`` are those of ``taichi-pend reproduce --only fig5b`` (the same
config fingerprint, so the same data); change them to draw a variant, e.g. other ``n_sines``.
"""

import argparse

import matplotlib.pyplot as plt

import taichi_pend as tp

plt.switch_backend("agg")  # files only, no window


def main(argv=None):
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--quick", action="store_true", help="three N, A in steps of 0.1 A_c, 20 runs, in seconds")
    parser.add_argument("--model", choices=("linear", "nonlinear"), default="linear")
    parser.add_argument("--out", default="fig5b.png")
    args = parser.parse_args(argv)

    ds = tp.scan(**tp.experiment_config("fig5b", quick=args.quick, model=args.model))  # Fig. 5a's scan

    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    tp.plot_collapse(ds, ax)
    ax.legend(ncol=2, fontsize=8)
    ax.set_title(f"Fig. 5b: collapse under A -> N^(1/2) A ({args.model} model)")
    fig.savefig(args.out, dpi=130)
    return ds


if __name__ == "__main__":
    main()

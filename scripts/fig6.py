"""The paper's Fig. 6: the numerical critical amplitude (the smallest swept A with p = 1) against N,
with the analytic A_c.

    python scripts/fig6.py [--quick] [--model nonlinear] [--out fig6.png]

The keywords of ``tp.scan`` are those of ``taichi-pend reproduce --only fig6`` (the same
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
    parser.add_argument("--out", default="fig6.png")
    args = parser.parse_args(argv)

    ds = tp.scan(**tp.experiment_config("fig6", quick=args.quick, model=args.model))  # Fig. 5a's scan

    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    tp.plot_critical_amplitude(ds, ax)
    ax.legend()
    ax.set_title(f"Fig. 6 ({args.model} model)")
    fig.savefig(args.out, dpi=130)
    return ds


if __name__ == "__main__":
    main()

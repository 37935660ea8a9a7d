"""The paper's Fig. 1: survival probability p over (omega_min, omega_max) at A = A_c, l = g, for N = 10, 25,
50 and 100 (21 x 21 cells of 100 runs).

    python scripts/fig1.py [--quick] [--model nonlinear] [--out fig1.png]

The keywords of ``tp.scan`` are those of ``taichi-pend reproduce --only fig1`` (the same
config fingerprint, so the same data); change them to draw a variant, e.g. ``n_runs=1000`` or
``length=2.0``.
"""

import argparse

import matplotlib.pyplot as plt

import taichi_pend as tp

plt.switch_backend("agg")  # files only, no window


def main(argv=None):
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--quick", action="store_true", help="5 x 5 cells of 20 runs, in seconds")
    parser.add_argument("--model", choices=("linear", "nonlinear"), default="linear")
    parser.add_argument("--out", default="fig1.png")
    args = parser.parse_args(argv)

    ds = tp.scan(**tp.experiment_config("fig1", quick=args.quick, model=args.model))

    fig, axes = plt.subplots(2, 2, figsize=(9.4, 8), constrained_layout=True)
    tp.plot_diagrams(ds, axes, dim="n_sines", title=lambda n: f"$N = {n:g}$, $l = g$, $A = A_c$")
    fig.suptitle(f"Fig. 1: survival probability ({args.model} model)")
    fig.savefig(args.out, dpi=130)
    return ds


if __name__ == "__main__":
    main()

"""The paper's Fig. 4: stability diagrams p(omega_min, omega_max) at A = A_c, N = 100, for six pendulum
lengths l = 0.5 ... 9.8 m.

    python scripts/fig4.py [--quick] [--model nonlinear] [--out fig4.png]

The keywords of ``tp.scan`` are those of ``taichi-pend reproduce --only fig4`` (the same
config fingerprint, so the same data); change them to draw a variant, e.g. other ``length``
values.
"""

import argparse

import matplotlib.pyplot as plt

import taichi_pend as tp

plt.switch_backend("agg")  # files only, no window


def main(argv=None):
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--quick", action="store_true", help="5 x 5 cells of 20 runs, in seconds")
    parser.add_argument("--model", choices=("linear", "nonlinear"), default="linear")
    parser.add_argument("--out", default="fig4.png")
    args = parser.parse_args(argv)

    ds = tp.scan(**tp.experiment_config("fig4", quick=args.quick, model=args.model))

    fig, axes = plt.subplots(2, 3, figsize=(14.1, 8), constrained_layout=True)
    tp.plot_diagrams(ds, axes, dim="length", title=lambda ell: f"$l = {ell:g}$ m, $N = 100$, $A = A_c$")
    fig.suptitle(f"Fig. 4: survival probability against pendulum length ({args.model} model)")
    fig.savefig(args.out, dpi=130)
    return ds


if __name__ == "__main__":
    main()

"""The paper's Table I: per pendulum length, the largest survival probability over Fig. 4's grid
and its cell (ties: the smallest omega_min, then the smallest omega_max).

    python scripts/table1.py [--quick] [--model nonlinear] [--out table1.md]

The keywords of ``tp.scan`` are those of ``taichi-pend reproduce --only table1`` (the same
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
    parser.add_argument("--out", default="table1.md")
    args = parser.parse_args(argv)

    ds = tp.scan(**tp.experiment_config("table1", quick=args.quick, model=args.model))  # Fig. 4's scan

    rows = ["| l (m) | omega_min | omega_max | p_max |", "|---|---|---|---|"]
    for ell in ds.length.values:
        p = ds.p.sel(length=ell).stack(cell=("omega_min", "omega_max"))
        omega_min, omega_max = p.idxmax("cell").item()  # the first maximum in C order
        rows.append(f"| {ell:g} | {omega_min:g} | {omega_max:g} | {float(p.max()):.2f} |")
    with open(args.out, "w") as fh:
        fh.write("\n".join(rows) + "\n")
    return ds


if __name__ == "__main__":
    main()

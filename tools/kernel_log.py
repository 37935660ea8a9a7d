"""Sum up a kernel log of the test suite: which kernel specialisations it builds, how often, and
which tests build them.

    TAICHI_PEND_KERNEL_LOG=kernels.tsv pytest ...
    python tools/kernel_log.py kernels.tsv

A kernel is built once per process and Taichi runtime: a test that re-initialises Taichi (another
arch, another thread count) builds its kernels again, which Taichi's offline cache then loads
instead of compiling, where an earlier run compiled the same specialisation (the same kernel on
a workspace of the same size).  The distinct (arch, kernel) lines are what a cold suite compiles
in this process; the tests' own subprocesses (the command line, the benchmarks) are not logged.
"""

from __future__ import annotations

import argparse
import collections


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("log", help="the file TAICHI_PEND_KERNEL_LOG named")
    parser.add_argument("--tests", action="store_true", help="also list the builds of each test")
    args = parser.parse_args(argv)
    builds = []
    with open(args.log, encoding="utf-8") as log:
        for line in log:
            test, arch, kernel = line.rstrip("\n").split("\t")
            builds.append((test, arch, kernel))
    first, count = {}, collections.Counter()
    for test, arch, kernel in builds:
        first.setdefault((arch, kernel), test)
        count[arch, kernel] += 1
    print(f"{len(builds)} builds of {len(count)} distinct kernels (arch, kernel)")
    print("builds  arch    kernel  [first built by]")
    for (arch, kernel), n in sorted(count.items(), key=lambda item: (item[0][0], item[0][1])):
        print(f"{n:6d}  {arch:6s}  {kernel}  [{first[arch, kernel]}]")
    if args.tests:
        per_test = collections.defaultdict(list)
        for test, arch, kernel in builds:
            per_test[test].append(f"{arch}: {kernel}")
        for test, kernels in per_test.items():
            print(f"\n{test}: {len(kernels)}")
            for kernel in kernels:
                print(f"    {kernel}")


if __name__ == "__main__":
    main()

"""Benchmark of the plant core: static equilibrium, eigenmodes, rhs + Jacobian for n = 5, 50, 200.

Run:  python tests/benchmarks/bench_core.py [--repeats 15]
Prints the median wall time of each operation and the cost ratio from n = 50 to n = 200 (target:
at most 5x for the static equilibrium and for rhs + Jacobian, i.e. linear growth in n). All sizes
are measured side by side in one run, after a warm-up that compiles the numba kernels.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.linear import linearize, modes
from conedea_plant.statics import equilibrium


def median_time(fn, repeats: int, inner: int = 1) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - t) / inner)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args()
    base = default_parameters()
    sizes = (5, 50, 200)
    rows = {}
    for n in sizes:
        model = ConeDEA(base.replace(n=n))
        eq = equilibrium(model, 1500.0)  # warm-up (compiles on the first run only)
        x = np.concatenate([eq.q, 1e-3 * np.ones(model.N)])
        u = (1500.0, 0.0)
        rows[n] = {
            "static equilibrium (0 -> 1.5 kV)": median_time(lambda: equilibrium(model, 1500.0), args.repeats),
            "linearise + eigenmodes": median_time(lambda: modes(linearize(model, 1500.0, start=eq)), args.repeats),
            "rhs": median_time(lambda: model.rhs(0.0, x, u), args.repeats, inner=200),
            "rhs + Jacobian": median_time(lambda: (model.rhs(0.0, x, u), model.rhs_jacobian(0.0, x, u)),
                                          args.repeats, inner=200),
            "Newton step (I - gJ)^-1 b": median_time(
                lambda: model.rhs_jacobian(0.0, x, u).solve_shifted(1e-5, x), args.repeats, inner=200),
        }
    names = list(rows[sizes[0]])
    print(f"median of {args.repeats} runs [ms]")
    print(f"{'operation':34s}" + "".join(f"{'n = ' + str(n):>12s}" for n in sizes) + f"{'200/50':>10s}")
    for name in names:
        print(f"{name:34s}" + "".join(f"{rows[n][name] * 1e3:12.4f}" for n in sizes)
              + f"{rows[200][name] / rows[50][name]:10.2f}x")


if __name__ == "__main__":
    main()

"""Benchmark of the periodic solver's cost in the number of elements: one THD point (sine drive,
V0 = 1.5 kV, Va = 600 V, 2 kHz, 16 harmonics, pressure included) at n = 5 ... 800 with the banded
Newton solve, its traced peak memory, and the dense reference side by side at small n.

Run:  python tests/benchmarks/bench_periodic.py [--repeats 5] [--sizes 5 50 200 400 800]
Single-threaded BLAS (set here before numpy loads). Targets (issue 14): n = 5 <= 20 ms; n = 200
<= 5 s and <= 500 MB; n = 400 and 800 <= 20 s; time(200) / time(50) <= 5.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from dataclasses import replace  # noqa: E402

import numpy as np  # noqa: E402

from conedea_plant import ConeDEA, default_parameters  # noqa: E402
from conedea_plant.periodic import periodic_steady_state  # noqa: E402

F = 2000.0


def point(n: int, solver: str = "banded") -> float:
    model = ConeDEA(replace(default_parameters(), n=n))
    sol = periodic_steady_state(model, lambda t: 1500.0 + 600.0 * np.sin(2 * np.pi * F * t), F,
                                linear_solver=solver)
    return sol.pressure_harmonics().thd


def timed(n: int, repeats: int, solver: str = "banded") -> tuple[float, float, float]:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        thd = point(n, solver)
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times), thd


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 50, 200, 400, 800])
    ap.add_argument("--dense", type=int, nargs="*", default=[5, 20, 40], help="sizes for the dense reference")
    args = ap.parse_args()
    point(5)  # warm-up: numba caches
    medians = {}
    print("n      banded min / median      traced peak   THD")
    for n in args.sizes:
        reps = args.repeats if n <= 200 else max(1, args.repeats // 2)
        lo, med, thd = timed(n, reps)
        tracemalloc.start()
        point(n)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        medians[n] = med
        print(f"{n:4d}  {lo * 1e3:9.1f} / {med * 1e3:9.1f} ms  {peak / 1e6:9.1f} MB   {thd:.6f}", flush=True)
    if 50 in medians and 200 in medians:
        print(f"time(200) / time(50) = {medians[200] / medians[50]:.2f}")
    for n in args.dense:
        _, med_b, thd_b = timed(n, 3)
        _, med_d, thd_d = timed(n, 1, "dense")
        print(f"n = {n:3d}: dense {med_d * 1e3:8.1f} ms, banded {med_b * 1e3:7.1f} ms ({med_d / med_b:5.1f}x); "
              f"THD differs by {abs(thd_b - thd_d):.1e}", flush=True)
    print(f"process max RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()

"""Benchmark: a 1000-point SPL curve (20 Hz - 3 kHz, with its pumping-mode part) for n = 5, 50, 200.

Not collected by pytest. Run with
    PYTHONPATH=fmu_src:system python tests/benchmarks/bench_linear.py [--sizes 5 50 200]

Single-threaded BLAS (set here before numpy loads): with two BLAS threads on a shared 2-core machine
the n = 5 curve took 16 ms instead of 1.2 ms (medians of 21, load average 5), which is contention,
not the code.

For each n and solver it prints the median of several runs of
- ``warm``: ``LinearPlant.spl_curve`` on a plant whose one-off by-products (undamped modes of Eq. 19,
  first-order eigendecomposition) are already computed, i.e. one more curve at the same bias;
- ``cold``: a fresh ``LinearPlant`` on the same linearised model plus the curve, i.e. everything
  after the equilibrium (modes, eigendecomposition, solves, kernel);
and, once per n, the equilibrium + linearisation (``linearize``). Ratios are taken against the
dense solve per frequency, measured in the same run.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from conedea.analysis.linear import AUTO_MODAL_MAX_COORDINATES, LinearPlant  # noqa: E402
from conedea_plant import ConeDEA, default_parameters  # noqa: E402
from conedea_plant.linear import linearize  # noqa: E402

#: n, runs, runs of the dense solve (the slow reference: about a minute of CPU at n = 200)
SIZES = {5: (21, 5), 50: (9, 3), 200: (7, 1)}

FREQS = np.geomspace(20.0, 3000.0, 1000)
BIAS, AMPLITUDE = 1500.0, 200.0


def median_time(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), choices=list(SIZES),
                    help="numbers of elements (default: 5 50 200)")
    ap.add_argument("--no-dense", action="store_true",
                    help="leave out the dense reference (its ratio and the agreement of the methods)")
    args = ap.parse_args()
    print(f"1000-point SPL curve (with the pumping-mode part), V0 = {BIAS:g} V; medians [ms]")
    print(f"{'n':>4} {'N':>4} {'method':>7} {'warm':>9} {'cold':>9} {'dense/warm':>11}   linearize")
    for n in args.sizes:
        runs, dense_runs = SIZES[n]
        model = ConeDEA(default_parameters().replace(n=n))
        linearize(model, BIAS)  # compile / warm caches
        t_lin = median_time(lambda: linearize(model, BIAS), 3)
        lin = linearize(model, BIAS)
        rows = {}
        methods = ("banded", "modal") if args.no_dense else ("dense", "banded", "modal")
        for method in methods:
            plant = LinearPlant(lin)
            plant.spl_curve(FREQS, AMPLITUDE, method=method)  # warm: modes / eigendecomposition cached
            r = dense_runs if method == "dense" else runs
            warm = median_time(lambda: plant.spl_curve(FREQS, AMPLITUDE, method=method), r)
            cold = median_time(lambda: LinearPlant(lin).spl_curve(FREQS, AMPLITUDE, method=method), r)
            rows[method] = (warm, cold)
        auto = "modal" if model.N <= AUTO_MODAL_MAX_COORDINATES else "banded"
        for method, (warm, cold) in rows.items():
            mark = " (auto)" if method == auto else ""
            ratio = f"{rows['dense'][0] / warm:11.1f}" if "dense" in rows else f"{'-':>11}"
            print(f"{n:4d} {model.N:4d} {method:>7} {warm * 1e3:9.2f} {cold * 1e3:9.2f} "
                  f"{ratio}   {t_lin * 1e3:.1f}{mark}")
        if args.no_dense:
            continue
        # the agreement of the methods on this curve (the tests check it on other grids)
        ref = LinearPlant(lin).spl_curve(FREQS, AMPLITUDE, method="dense").spl_db
        for method in ("banded", "modal"):
            got = LinearPlant(lin).spl_curve(FREQS, AMPLITUDE, method=method).spl_db
            print(f"{'':14} max |SPL_{method} - SPL_dense| = {np.max(np.abs(got - ref)):.2e} dB")


if __name__ == "__main__":
    main()

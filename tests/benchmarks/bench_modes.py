"""Benchmark of the eigenmodes at large n: the modes below 3 kHz (and the first 20) at V0 = 1.5 kV
by the shift-invert Lanczos solve, against the dense solve side by side where that is affordable.

Run:  python tests/benchmarks/bench_modes.py [--repeats 5]
Single-threaded BLAS (set here before numpy loads). Target (issue 14): n = 5000 with fmax = 3 kHz
in seconds.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from conedea_plant import ConeDEA, default_parameters  # noqa: E402
from conedea_plant.linear import linearize, modes  # noqa: E402


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    modes(linearize(ConeDEA(default_parameters().replace(n=400)), 1500.0), fmax=3000.0)  # warm-up
    print("   n      N   linearize   modes < 3 kHz (min / median)   first 20      dense (all)")
    for n in (200, 1000, 2000, 5000):
        model = ConeDEA(default_parameters().replace(n=n))
        _, t_lin, lin = timed(lambda: linearize(model, 1500.0), 1)
        lo, med, md = timed(lambda: modes(lin, fmax=3000.0), args.repeats)
        _, med20, _ = timed(lambda: modes(lin, count=20, method="sparse"), args.repeats)
        dense = ""
        if model.N <= 2000:
            _, t_dense, _ = timed(lambda: modes(lin, method="dense"), 1)
            dense = f"{t_dense:8.2f} s ({t_dense / med:5.0f}x)"
        print(f"{n:5d} {model.N:6d} {t_lin:8.2f} s   {lo * 1e3:7.1f} / {med * 1e3:7.1f} ms ({md.frequencies_hz.size} modes)"
              f"   {med20 * 1e3:7.1f} ms   {dense}", flush=True)


if __name__ == "__main__":
    main()

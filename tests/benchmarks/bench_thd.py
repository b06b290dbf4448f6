"""Benchmark of distortion: one THD point (n = 5) by the periodic solver against the co-simulation
run to a detected steady state (same point, side by side), and the Fig. 7 sweep (60 frequencies,
both drives) on every core.

Run:  python tests/benchmarks/bench_thd.py [--repeats 5]
Targets (issue 6): a point within 0.2 s by the periodic solver; the sweep within 30 s on 2 cores.
Single-threaded BLAS (set here before numpy loads; the sweep's processes inherit it): with two BLAS
threads on a shared 2-core machine the periodic point took 156 ms instead of 32 ms (load average 4-5).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from conedea.analysis.distortion_cosim import thd_cosim  # noqa: E402
from conedea.cosim.speaker import fmu_directory  # noqa: E402
from conedea.analysis.distortion import run_sweep, thd_periodic  # noqa: E402
from conedea_plant import default_parameters  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    p = default_parameters()
    folder = fmu_directory(p.n)
    thd_periodic(p, 1500, 600, 400, "sine")  # warm-up: numba caches
    for f, drive in ((400.0, "sine"), (2000.0, "sqrt")):
        per, co = [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            a = thd_periodic(p, 1500, 600, f, drive)
            per.append(time.perf_counter() - t)
            t = time.perf_counter()
            b = thd_cosim(p, 1500, 600, f, drive, fmu_dir=folder)
            co.append(time.perf_counter() - t)
        mp, mc = statistics.median(per), statistics.median(co)
        print(f"{drive:4s} {f:6.0f} Hz: periodic {mp * 1e3:7.1f} ms (THD {a.thd:.5f}), co-simulation {mc:6.2f} s "
              f"({b.settings['periods']} periods, THD {b.thd:.5f}); speed-up {mc / mp:5.0f}x")
    sweeps = []
    for _ in range(max(1, args.repeats // 2)):
        out = tempfile.mkdtemp(prefix="conedea-bench-sweep-")
        t = time.perf_counter()
        run_sweep(p, 1500, 600, np.geomspace(100, 3000, 60), ["sine", "sqrt"], out)
        sweeps.append(time.perf_counter() - t)
        shutil.rmtree(out)
    print(f"Fig. 7 sweep, 60 frequencies x 2 drives: {statistics.median(sweeps):.1f} s (median of {len(sweeps)})")


if __name__ == "__main__":
    main()

"""Benchmark of the designer tools (issue 16), medians of several runs:

- sensitivities of a 200-point SPL curve to 5 parameters at n = 5 (target <= 50 ms) and n = 40;
- direct against central sensitivities of the modes (the direct method's saving), n = 5 and 40;
- a 2-parameter fit to a synthetic 120-point SPL measurement at n = 5 (target <= 10 s);
- a 200-sample Monte Carlo study of THD at one frequency: in 2 local processes and on
  a 2-worker local Dask cluster (processes), side by side, with the largest difference between them.

Run:  python tests/benchmarks/bench_design.py [--repeats 5] [--samples 200]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from conedea.design.fit import fit, model_level
from conedea.design.measurement import Measurement
from conedea.design.quantities import QuantitySpec
from conedea.design.sensitivity import sensitivities
from conedea.design.study import parse_tolerances, run_study
from conedea_plant import default_parameters

NAMES = ["t0", "lambda_p", "C10", "k_e", "M_e"]


def timed(fn, repeats: int) -> tuple[float, float]:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), min(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--samples", type=int, default=200)
    args = ap.parse_args()
    p5 = default_parameters()
    spl = QuantitySpec("spl", frequencies=tuple(np.geomspace(20, 3000, 200).tolist()))
    for n in (5, 40):
        p = p5.replace(n=n)
        sensitivities(p, spl, NAMES)  # warm-up
        med, low = timed(lambda: sensitivities(p, spl, NAMES), args.repeats)
        print(f"SPL sensitivities, 200 points x 5 parameters, n = {n}: median {1e3 * med:.1f} ms (min {1e3 * low:.1f} ms)")
        modes = QuantitySpec("modes", count=9)
        d, _ = timed(lambda: sensitivities(p, modes, NAMES, "direct"), args.repeats)
        c, _ = timed(lambda: sensitivities(p, modes, NAMES, "central"), args.repeats)
        print(f"mode sensitivities, 9 modes x 5 parameters, n = {n}: direct {1e3 * d:.1f} ms, central {1e3 * c:.1f} ms "
              f"(ratio {c / d:.2f})")
    true = p5.replace(t0=p5.t0 * 1.15, k_e=p5.k_e * 0.85)
    f = np.geomspace(50, 3000, 120)
    level, _ = model_level(true, "spl", f, 1500.0, 200.0)
    meas = Measurement(f, level + np.random.default_rng(1).normal(0, 0.3, f.size), None, "synthetic")
    med, low = timed(lambda: fit(p5, meas, ["t0", "k_e"]), args.repeats)
    res = fit(p5, meas, ["t0", "k_e"])
    print(f"2-parameter fit (4 starts, {res.evaluations} evaluations), n = 5: median {med:.2f} s (min {low:.2f} s); "
          f"t0 {res.fitted.t0 / true.t0 - 1:+.2e}, k_e {res.fitted.k_e / true.k_e - 1:+.2e} relative to the truth")
    thd = QuantitySpec("thd", amplitude=600.0, frequencies=(400.0,))
    tol = parse_tolerances("t0=5%,lambda_p=2%")
    runs = {}
    t = time.perf_counter()
    runs["processes"] = run_study(p5, thd, tol, args.samples, seed=1, workers=2)
    print(f"THD study, {args.samples} samples, 2 local processes: {time.perf_counter() - t:.1f} s")
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        t = time.perf_counter()
        runs["dask"] = run_study(p5, thd, tol, args.samples, seed=1, dask_address=cluster.scheduler_address)
        print(f"THD study, {args.samples} samples, 2-worker local Dask cluster: {time.perf_counter() - t:.1f} s "
              "(cluster start not included)")
    a, b = runs["processes"].values, runs["dask"].values
    print(f"largest relative difference between the two runs' THD values: {np.max(np.abs(a / b - 1)):.1e} "
          "(the same draws; the solves agree to their tolerance)")
    st = runs["processes"].statistics()
    print(f"THD at 400 Hz: nominal {100 * runs['processes'].nominal[0]:.2f} %, "
          f"mean {100 * st['mean'][0]:.2f} %, std {100 * st['std'][0]:.2f} %, 5-95 %: {100 * st['p5'][0]:.2f} - "
          f"{100 * st['p95'][0]:.2f} %")


if __name__ == "__main__":
    main()

"""CPU time of one DEA communication step in-process (``DeaIntegrator.step`` + ``plant_outputs``) at
48 kHz, a 1 kHz sine of 600 V about 1500 V, rtol 1e-4 (the FMU's default), n = 5 and 50.

    python tests/benchmarks/bench_dea_step.py [--runs 9] [--steps 1000]

Prints the least CPU time per step over ``--runs`` runs (process time, and the minimum: both are
robust on a shared machine where wall-clock medians are not). Uses only the public API, so the same
script measures an older checkout side by side.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.integrator import DeaIntegrator
from conedea_plant.statics import equilibrium

H = 1 / 48000


def per_step_us(n: int, runs: int, steps: int) -> float:
    model = ConeDEA(default_parameters().replace(n=n))
    it = DeaIntegrator(model, equilibrium(model, 1500.0).q, rtol=1e-4, h_max=1e-3, method="esdirk3")
    y = np.empty(8 * n + 5)
    k = 0

    def run(m):
        nonlocal k
        t0 = time.process_time()
        for _ in range(m):
            it.step(H, 1500 + 600 * math.sin(2 * math.pi * 1000 * k * H))
            it.plant_outputs(y)
            k += 1
        return (time.process_time() - t0) / m * 1e6

    run(300)  # warm-up (compiles on the first run only)
    return min(run(steps) for _ in range(runs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--steps", type=int, default=1000)
    args = ap.parse_args()
    print("  ".join(f"n = {n}: {per_step_us(n, args.runs, args.steps):.2f} us" for n in (5, 50)))


if __name__ == "__main__":
    main()

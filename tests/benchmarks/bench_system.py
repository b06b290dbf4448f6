"""Real-time factor of the loudspeaker co-simulation (driver -> DEA -> radiator FMUs on our master)
at a 48 kHz communication step, for n = 5 and 20, with the share of each FMU and of the master,
beside the same chain run in-process through the core (no FMI).

Run:  python tests/benchmarks/bench_system.py [--seconds 0.25] [--repeats 5]
Real-time factor = wall time / simulated time (<= 1 is real time). Medians of the repeats; the
FMI and in-process paths are measured alternately in one run.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from conedea.master import CoSimulation
from conedea.speaker import fmu_directory, speaker_system
from conedea_plant import ConeDEA, default_parameters, drives
from conedea_plant.integrator import DeaIntegrator, output_size
from conedea_plant.statics import equilibrium
from conedea_plant.streaming import StreamingRadiator

H = 1.0 / 48000.0
V0, VA, F = 1500.0, 600.0, 1000.0


def fmi_chain(params, steps, folder):
    system = speaker_system(params, "sine", {"V0": V0, "Va": VA, "f": F}, fmu_dir=folder)
    with CoSimulation(system).session(H, record=[("radiator", "p")]) as run:
        run.advance(480)  # warm-up: the first steps pay for caches
        for comp in run._comps:
            comp.seconds = 0.0
        t = time.perf_counter()
        run.advance(steps)
        wall = time.perf_counter() - t
        shares = run.component_seconds()
    return wall, shares


def in_process_chain(params, steps):
    model = ConeDEA(params)
    n = params.n
    eq = equilibrium(model, V0)
    it = DeaIntegrator(model, eq.q, rtol=1e-4, h_max=1e-3, method="esdirk3")
    it.state.a[:] = it.acceleration(eq.q, np.zeros(model.N), V0, 0.0)
    radiator = StreamingRadiator(n, params.h_r, params.rho0, params.c0)
    y = np.empty(output_size(n))
    it.plant_outputs(y)
    e0 = 4 * n
    t0 = time.perf_counter()
    for k in range(steps + 480):
        if k == 480:
            t0 = time.perf_counter()
        t = k * H
        radiator.push(t, t + H, y[0:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:4 * n], y[e0 + n], y[e0 + 3 * (n + 1) + n])
        it.step(H, drives.sine(t + H, V0, VA, F))
        it.plant_outputs(y)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=0.25, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    steps = int(round(args.seconds / H))
    print(f"{steps} steps of 1/48 kHz per run, medians of {args.repeats} runs")
    for n in (5, 20):
        params = default_parameters().replace(n=n)
        folder = fmu_directory(n)
        fmi, inproc, shares = [], [], []
        for _ in range(args.repeats):
            wall, share = fmi_chain(params, steps, folder)
            fmi.append(wall)
            shares.append(share)
            inproc.append(in_process_chain(params, steps))
        wall, base = statistics.median(fmi), statistics.median(inproc)
        per = {c: statistics.median(s[c] for s in shares) for c in shares[0]}
        master = wall - sum(per.values())
        sim = steps * H
        print(f"n = {n:3d}: FMI chain real-time factor {wall / sim:5.2f} ({wall / steps * 1e6:6.1f} us/step); "
              f"in-process {base / sim:5.2f} ({base / steps * 1e6:6.1f} us/step); FMI / in-process {wall / base:4.2f}")
        print("         shares: " + ", ".join(f"{c} {100 * s / wall:4.1f} %" for c, s in per.items())
              + f", master {100 * master / wall:4.1f} %")


if __name__ == "__main__":
    main()

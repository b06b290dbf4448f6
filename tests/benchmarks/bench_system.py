"""Real-time factor of the loudspeaker co-simulation at a 48 kHz communication step, for n = 5 and 20,
with the share of each FMU and of the master, beside the same scene run in-process through the core:

- separate FMI chain: driver -> radiator, DEA FMUs (23 links at n = 5) on our master;
- fused FMI chain: driver -> speaker FMU (DEA and radiator in one block, one link);
- in-process, separate core objects (``DeaIntegrator`` + ``StreamingRadiator``, the baseline of
  issue 5);
- in-process, the fused core block (``conedea_plant.fused.FusedSpeaker``, what the fused FMU runs).

Run:  PYTHONPATH=fmu_src:system python tests/benchmarks/bench_system.py [--seconds 0.25] [--repeats 5]
Real-time factor = wall time / simulated time (<= 1 is real time). Medians of the repeats; the
four paths are measured in turn within each repeat, so that drifts of the machine hit all alike.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from conedea.cosim.master import CoSimulation
from conedea.cosim.speaker import fmu_directory, speaker_system
from conedea_plant import ConeDEA, default_parameters, drives
from conedea_plant.fused import FusedSpeaker
from conedea_plant.integrator import DeaIntegrator, output_size
from conedea_plant.options import Options
from conedea_plant.statics import equilibrium
from conedea_plant.streaming import StreamingRadiator

H = 1.0 / 48000.0
V0, VA, F = 1500.0, 600.0, 1000.0


def fmi_chain(params, steps, folder, fused=False):
    system = speaker_system(params, "sine", {"V0": V0, "Va": VA, "f": F}, Options(fmus="fused" if fused else "separate"),
                            fmu_dir=folder)
    with CoSimulation(system).session(H, record=[("speaker" if fused else "radiator", "p")]) as run:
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
        radiator.push(t, t + H, y[0:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:4 * n], y[e0 + (n + 1) + n], y[e0 + 3 * (n + 1) + n])  # z_disc = z[n], v_disc = vz[n]
        it.step(H, drives.sine(t + H, V0, VA, F))
        it.plant_outputs(y)
    return time.perf_counter() - t0


def in_process_fused(params, steps):
    model = ConeDEA(params)
    eq = equilibrium(model, V0)
    it = DeaIntegrator(model, eq.q, rtol=1e-4, h_max=1e-3, method="esdirk3")
    it.state.a[:] = it.acceleration(eq.q, np.zeros(model.N), V0, 0.0)
    speaker = FusedSpeaker(it, params.h_r, params.rho0, params.c0, V=V0)
    t0 = time.perf_counter()
    for k in range(steps + 480):
        if k == 480:
            t0 = time.perf_counter()
        t = k * H
        speaker.step(t, H, drives.sine(t + H, V0, VA, F))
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
        runs = {"separate": [], "fused": [], "in-process": [], "in-process fused": []}
        shares = {"separate": [], "fused": []}
        for _ in range(args.repeats):
            for label, fused in (("separate", False), ("fused", True)):
                wall, share = fmi_chain(params, steps, folder, fused)
                runs[label].append(wall)
                shares[label].append(share)
            runs["in-process"].append(in_process_chain(params, steps))
            runs["in-process fused"].append(in_process_fused(params, steps))
        med = {k: statistics.median(v) for k, v in runs.items()}
        sim = steps * H
        print(f"n = {n:3d}: real-time factor (us/step)")
        for label, wall in med.items():
            print(f"    {label:17s} {wall / sim:5.2f} ({wall / steps * 1e6:6.1f} us/step)")
        base, base_fused = med["in-process"], med["in-process fused"]
        for label in ("separate", "fused"):
            wall = med[label]
            per = {c: statistics.median(s[c] for s in shares[label]) for c in shares[label][0]}
            master = wall - sum(per.values())
            print(f"    {label} FMI chain: / in-process {wall / base:4.2f}, / in-process fused {wall / base_fused:4.2f}; "
                  "shares " + ", ".join(f"{c} {100 * t / wall:4.1f} %" for c, t in per.items())
                  + f", master {100 * master / wall:4.1f} %")
        print(f"    separate FMI / fused FMI {med['separate'] / med['fused']:4.2f}")


if __name__ == "__main__":
    main()

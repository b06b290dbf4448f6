"""Air loading in the time domain (conedea_plant.air_time): what the added-mass limit costs per DEA
step, and where it holds (its SPL against the full frequency-dependent impedance).

    python tests/benchmarks/bench_air_time.py [--runs 7] [--steps 1000] [--band]

Cost: CPU time of one in-process communication step (``DeaIntegrator.step`` + ``plant_outputs``) at
48 kHz, a 1 kHz sine of 600 V about 1500 V, rtol 1e-4 (the FMU's default), n = 5 and 40, with and
without ``air_loading``; the runs alternate (off, on, off, on, ...) so that the ratio is measured side
by side; prints the medians over ``--runs`` runs of ``--steps`` steps (process time), their ratio, the
Newton iterations and factorisations per step, and the one-off set-up (``air_load``: the static
quadrature of ``M_a``).

``--band``: the band of validity. The on-axis SPL of the linear analysis (1500 V bias, 1 V, disc
radiation off) with the added mass ``M + M_a(0)`` (what the time domain integrates) against the full
``Z(w)`` (``M_a(w)`` and the radiation resistance ``R_a(w)``), 20 Hz - 3 kHz: the largest difference
in dB per band, and mode 2 in both.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.air_time import added_mass_at
from conedea_plant.integrator import DeaIntegrator

from alternate import off_on_step_costs
from conedea_plant.statics import equilibrium

H = 1 / 48000


def _runner(n: int, air: bool):
    model = ConeDEA(default_parameters().replace(n=n))
    it = DeaIntegrator(model, equilibrium(model, 1500.0).q, rtol=1e-4, h_max=1e-3, method="esdirk3",
                       air_loading=air)
    y = np.empty(8 * n + 5)
    k = [0]

    def run(m):
        t0 = time.process_time()
        for _ in range(m):
            it.step(H, 1500 + 600 * math.sin(2 * math.pi * 1000 * k[0] * H))
            it.plant_outputs(y)
            k[0] += 1
        return (time.process_time() - t0) / m * 1e6

    return it, run


def step_costs(n: int, runs: int, steps: int) -> dict:
    its, runners = zip(*(_runner(n, air) for air in (False, True)))
    costs = off_on_step_costs(its, runners, runs, steps)
    model = its[0].model
    t0 = time.perf_counter()
    added_mass_at(model, its[0].state.q)
    setup = time.perf_counter() - t0
    return {"n": n, **costs, "setup_s": setup}


def band_of_validity(n: int = 5) -> list[str]:
    from conedea_plant.air_loading import air_load, modes_in_air
    from conedea_plant.linear import linearize
    from conedea_plant.radiator import pressure_kernel
    from conedea_plant.elements import spl_of_amplitude

    model = ConeDEA(default_parameters().replace(n=n))
    lin = linearize(model, 1500.0)
    q = lin.equilibrium.q
    air = air_load(model, q)
    f = np.geomspace(20.0, 3000.0, 400)
    w = 2 * np.pi * f
    K, M, B = lin.stiffness.toarray(), lin.mass.toarray(), lin.damping.toarray()
    base = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * B[None]
    added = base - w[:, None, None] ** 2 * air.added_mass()[None]
    full = base + air.dynamic_stiffness(w)
    kern = pressure_kernel(model, q, w)
    spl = {}
    for name, lhs in (("added", added), ("full", full)):
        dq = np.linalg.solve(lhs, np.broadcast_to(lin.d_voltage, (w.size, model.N))[..., None])[..., 0]
        spl[name] = spl_of_amplitude(np.abs(np.einsum("fn,fn->f", kern, dq)))
    diff = spl["added"] - spl["full"]
    lines = [f"band of validity (n = {n}, 1500 V, SPL of the added mass minus the full Z(w)):"]
    for lo, hi in ((20, 200), (200, 300), (300, 600), (600, 1000), (1000, 2000), (2000, 3000)):
        sel = (f >= lo) & (f < hi)
        lines.append(f"  {lo:5d}-{hi:5d} Hz: max |dSPL| = {np.max(np.abs(diff[sel])):.2f} dB")
    Ma = air.added_mass()
    f2_added = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M + Ma, K)).real)[1]) / (2 * np.pi)
    f2_full = modes_in_air(lin, air, count=2).frequencies_hz[1]
    lines.append(f"  mode 2: {f2_added:.1f} Hz (added mass) vs {f2_full:.1f} Hz (M_a(w) at its frequency)")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--band", action="store_true")
    args = ap.parse_args()
    print("| n | off [us/step] | air_loading [us/step] | ratio | Newton its/step off, on | factors/step off, on | set-up of M_a [s] |")
    print("|---|---|---|---|---|---|---|")
    for n in (5, 40):
        r = step_costs(n, args.runs, args.steps)
        print(f"| {n} | {r['off_us']:.1f} | {r['on_us']:.1f} | {r['ratio']:.2f} | {r['newton'][0]:.2f}, "
              f"{r['newton'][1]:.2f} | {r['jacobians'][0]:.3f}, {r['jacobians'][1]:.3f} | {r['setup_s']:.3f} |")
    if args.band:
        print("\n".join(band_of_validity()))


if __name__ == "__main__":
    main()

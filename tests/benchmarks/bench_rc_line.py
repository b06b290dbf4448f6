"""The electrodes' RC line in the time domain (conedea_plant.rc_line, periodic_rc): what it costs per
DEA step and per THD point, and that without it nothing changes.

    python tests/benchmarks/bench_rc_line.py [--runs 5] [--steps 1000] [--thd] [--n 5 40] [--thd-n 5]

Step cost: CPU time of one in-process communication step (``DeaIntegrator.step`` + ``plant_outputs``
+ the charge outputs) at 48 kHz, a 1 kHz sine of 600 V about 1500 V, rtol 1e-4 (the FMU's default),
with ``R_sq`` = 0 and 1e5 ohm/sq; the runs alternate (off, on, off, ...) so that the ratio is
measured side by side; medians over ``--runs`` runs of ``--steps`` steps (process time), with the
Newton iterations, factorisations and internal steps (accepted and rejected) per step.

``--thd``: the CPU time of one THD point by the periodic solver (1500 V, 600 V, 400 Hz; 16
harmonics) with and without the line, at the ``--thd-n`` sizes (both banded, O(n H^3) per Newton step).

Also printed: ``R_sq = 0`` gives the paper's step (``DeaIntegrator._step is integrator.step``) and the
disc's position after 200 steps in hexadecimal, to compare bit for bit with an older checkout.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from conedea_plant import ConeDEA, default_parameters
from conedea_plant import integrator as integ_mod
from conedea_plant.integrator import DeaIntegrator

from alternate import off_on_step_costs
from conedea_plant.statics import equilibrium

H = 1 / 48000


def _runner(n: int, R_sq: float):
    from conedea_plant.rc_line import charge_outputs_rc  # (here: paper_path runs on older checkouts)

    model = ConeDEA(default_parameters().replace(n=n, R_sq=R_sq))
    kwargs = {"V0": 1500.0} if R_sq > 0 else {}
    it = DeaIntegrator(model, equilibrium(model, 1500.0).q, rtol=1e-4, h_max=1e-3, method="esdirk3", **kwargs)
    y = np.empty(8 * n + 7)
    k = [0]

    def run(m):
        t0 = time.process_time()
        for _ in range(m):
            V = 1500 + 600 * math.sin(2 * math.pi * 1000 * k[0] * H)
            it.step(H, V)
            it.plant_outputs(y)
            if R_sq > 0:
                charge_outputs_rc(y, n, it.state.Q_el, H)
            else:
                integ_mod.charge_outputs(y, n, V, H)
            k[0] += 1
        return (time.process_time() - t0) / m * 1e6

    return it, run


def step_costs(n: int, runs: int, steps: int) -> dict:
    its, runners = zip(*(_runner(n, R) for R in (0.0, 1e5)))
    return {"n": n, **off_on_step_costs(its, runners, runs, steps)}


def thd_costs(n: int) -> tuple[float, float, float, float]:
    from conedea.analysis.distortion import thd_periodic

    out = []
    for R in (0.0, 1e5):
        params = default_parameters().replace(n=n, R_sq=R)
        thd_periodic(params, 1500.0, 600.0, 400.0)  # compiles
        t0 = time.process_time()
        point = thd_periodic(params, 1500.0, 600.0, 400.0)
        out += [time.process_time() - t0, point.thd]
    return tuple(out)


def paper_path() -> str:
    model = ConeDEA(default_parameters().replace(n=5))
    it = DeaIntegrator(model, equilibrium(model, 1500.0).q, rtol=1e-6)
    for k in range(200):
        it.step(H, 1500 + 600 * math.sin(2 * math.pi * 1000 * k * H))
    same = getattr(it, "_step", integ_mod.step) is integ_mod.step
    return f"R_sq = 0 takes integrator.step: {same}; z_disc after 200 steps = {float(it.state.q[-1]).hex()}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--n", type=int, nargs="+", default=[5, 40])
    ap.add_argument("--thd", action="store_true")
    ap.add_argument("--thd-n", type=int, nargs="+", default=[5])
    args = ap.parse_args()
    print(paper_path())
    print("| n | R_sq = 0 [us/step] | R_sq = 1e5 [us/step] | ratio | Newton its/step off, on | factors/step off, on "
          "| internal steps/step off, on |")
    print("|---|---|---|---|---|---|---|")
    for n in args.n:
        r = step_costs(n, args.runs, args.steps)
        print(f"| {n} | {r['off_us']:.1f} | {r['on_us']:.1f} | {r['ratio']:.2f} | {r['newton'][0]:.2f}, "
              f"{r['newton'][1]:.2f} | {r['jacobians'][0]:.3f}, {r['jacobians'][1]:.3f} | {r['steps'][0]:.2f}, "
              f"{r['steps'][1]:.2f} |")
    if args.thd:
        print("\n| n | THD point, R_sq = 0 [s] | R_sq = 1e5 [s] | ratio | THD off, on |")
        print("|---|---|---|---|---|")
        for n in args.thd_n:
            t0, thd0, t1, thd1 = thd_costs(n)
            print(f"| {n} | {t0:.2f} | {t1:.2f} | {t1 / t0:.1f} | {thd0:.5f}, {thd1:.5f} |")


if __name__ == "__main__":
    main()

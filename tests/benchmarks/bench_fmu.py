"""Microseconds per doStep of each conedea FMU at a 48 kHz communication step, beside the same step
taken in-process without FMI (not collected by pytest).

    PYTHONPATH=fmu_src:system python tests/benchmarks/bench_fmu.py [--steps 2000] [--runs 5]

For n = 5 and n = 50 elements it builds the FMUs into a temporary folder, then times, as medians over
``--runs`` runs of ``--steps`` steps each:
- ``doStep``: the FMI call alone (fmpy ``FMU2Slave.doStep``), inputs set beforehand;
- ``exchange``: one master cycle: setReal of every input, doStep, getReal of every output the
  next block needs;
- ``in-process``: the core's own step for the same work (DEA: ``DeaIntegrator.step`` plus
  ``plant_outputs``; radiator: ``StreamingRadiator.push``; driver: ``drives.sine``), and for the DEA the bare
  compiled committed step on the packed state (``integrator.step``: advance, tension check, roll-back).
The DEA is driven by a 1 kHz sine of 600 V about 1500 V (Eq. 21), rtol 1e-4 (the FMU's default).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

H = 1.0 / 48000.0
V0, VA, F = 1500.0, 600.0, 1000.0


def median_us(fn, steps, runs):
    times = []
    for _ in range(runs):
        times.append(fn(steps) / steps * 1e6)
    return statistics.median(times)


def bench_dea(path, n, steps, runs):
    from conftest import Slave
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.integrator import DeaIntegrator
    from conedea_plant.integrator import step as packed_step
    from conedea_plant.statics import equilibrium

    s = Slave(path, {"V": V0}, logging=False)
    vr_V = [s.vr["V"]]
    outs = [s.vr[f"{k}[{j}]"] for k in ("a_n", "S", "r_mid", "z_mid") for j in range(1, n + 1)]
    outs += [s.vr["z_disc"], s.vr["v_disc"]]
    fmu = s.fmu
    state = {"k": 0}

    def do_step_only(m):
        total = 0.0
        for _ in range(m):
            k = state["k"]
            fmu.setReal(vr_V, [V0 + VA * math.sin(2 * math.pi * F * k * H)])
            t0 = time.perf_counter()
            fmu.doStep(k * H, H)
            total += time.perf_counter() - t0
            state["k"] = k + 1
        return total

    def exchange(m):
        t0 = time.perf_counter()
        for _ in range(m):
            k = state["k"]
            fmu.setReal(vr_V, [V0 + VA * math.sin(2 * math.pi * F * k * H)])
            fmu.doStep(k * H, H)
            fmu.getReal(outs)
            state["k"] = k + 1
        return time.perf_counter() - t0

    do_step_only(200)  # warm up
    r_step = median_us(do_step_only, steps, runs)
    r_exch = median_us(exchange, steps, runs)
    s.close()

    model = ConeDEA(default_parameters().replace(n=n))
    eq = equilibrium(model, V0)
    it = DeaIntegrator(model, eq.q, rtol=1e-4, h_max=1e-3, method="esdirk3")
    from conedea_plant.integrator import output_size
    y = np.empty(output_size(n))
    kk = {"k": 0}

    def in_process(m):
        t0 = time.perf_counter()
        for _ in range(m):
            k = kk["k"]
            it.step(H, V0 + VA * math.sin(2 * math.pi * F * k * H))
            it.plant_outputs(y)
            kk["k"] = k + 1
        return time.perf_counter() - t0

    fb, ib = it.fb.copy(), it.ib.copy()  # the packed state, stepped by the compiled committed step
    hh = {"k": 0}

    def kernel(m):
        t0 = time.perf_counter()
        for _ in range(m):
            k = hh["k"]
            packed_step(fb, ib, H, V0 + VA * math.sin(2 * math.pi * F * k * H), 0.0)
            hh["k"] = k + 1
        return time.perf_counter() - t0

    in_process(200)
    r_in = median_us(in_process, steps, runs)
    kernel(200)
    r_kernel = median_us(kernel, steps, runs)
    substeps = it.state.stats[0] / max(kk["k"], 1)
    return r_step, r_exch, r_in, r_kernel, substeps


def bench_radiator(path, n, steps, runs):
    from conftest import Slave
    from conedea_plant.streaming import StreamingRadiator

    s = Slave(path, {}, logging=False)
    ins = [s.vr[f"{k}[{j}]"] for k in ("a_n", "S", "r_mid", "z_mid") for j in range(1, n + 1)]
    ins += [s.vr["z_disc"], s.vr["v_disc"]]
    vr_a = [s.vr[f"a_n[{j}]"] for j in range(1, n + 1)]
    base = [0.0] * n + [1e-3] * n + [0.02] * n + [0.005] * n + [0.01, 0.0]
    s.fmu.setReal(ins, base)
    fmu = s.fmu
    vr_p = [s.vr["p"]]
    state = {"k": 0}

    def do_step_only(m):
        total = 0.0
        for _ in range(m):
            k = state["k"]
            fmu.setReal(vr_a[:1], [math.sin(2 * math.pi * F * k * H)])
            t0 = time.perf_counter()
            fmu.doStep(k * H, H)
            total += time.perf_counter() - t0
            state["k"] = k + 1
        return total

    def exchange(m):
        t0 = time.perf_counter()
        for _ in range(m):
            k = state["k"]
            vals = list(base)
            vals[0] = math.sin(2 * math.pi * F * k * H)
            fmu.setReal(ins, vals)
            fmu.doStep(k * H, H)
            fmu.getReal(vr_p)
            state["k"] = k + 1
        return time.perf_counter() - t0

    do_step_only(300)
    r_step = median_us(do_step_only, steps, runs)
    r_exch = median_us(exchange, steps, runs)
    s.close()

    rad = StreamingRadiator(n, 1.0, 1.2, 343.0)
    a = np.zeros(n)
    S = np.full(n, 1e-3)
    rm = np.full(n, 0.02)
    zm = np.full(n, 0.005)
    kk = {"k": 0}

    def in_process(m):
        t0 = time.perf_counter()
        for _ in range(m):
            k = kk["k"]
            a[0] = math.sin(2 * math.pi * F * k * H)
            rad.push(k * H, (k + 1) * H, a, S, rm, zm, 0.01, 0.0)
            kk["k"] = k + 1
        return time.perf_counter() - t0

    in_process(300)
    return r_step, r_exch, median_us(in_process, steps, runs)


def bench_driver(path, steps, runs):
    from conftest import Slave
    from conedea_plant import drives

    s = Slave(path, {"f": F}, logging=False)
    fmu = s.fmu
    vr = [s.vr["V"]]
    state = {"k": 0}

    def do_step_only(m):
        t0 = time.perf_counter()
        for _ in range(m):
            fmu.doStep(state["k"] * H, H)
            state["k"] += 1
        return time.perf_counter() - t0

    def exchange(m):
        t0 = time.perf_counter()
        for _ in range(m):
            fmu.doStep(state["k"] * H, H)
            fmu.getReal(vr)
            state["k"] += 1
        return time.perf_counter() - t0

    do_step_only(300)
    r_step = median_us(do_step_only, steps, runs)
    r_exch = median_us(exchange, steps, runs)
    s.close()

    def in_process(m):
        t0 = time.perf_counter()
        for k in range(m):
            drives.sine(k * H, V0, VA, F, 0.0)
        return time.perf_counter() - t0

    return r_step, r_exch, median_us(in_process, steps, runs)


def breakdown(n, steps=2000):
    """Where the DEA step's time goes: each compiled piece timed in a compiled loop (no dispatch)."""
    from numba import njit

    from conedea_plant import ConeDEA, default_parameters, kernels
    from conedea_plant.integrator import DeaIntegrator, band_lu, band_lu_solve, force
    from conedea_plant.statics import equilibrium

    model = ConeDEA(default_parameters().replace(n=n))
    eq = equilibrium(model, V0)
    it = DeaIntegrator(model, eq.q, rtol=1e-4, method="esdirk3")
    c = it._consts
    q, v, out = eq.q.copy(), np.zeros(model.N), np.empty(model.N)

    @njit
    def loop_force(k, q, v, c, out):
        for _ in range(k):
            force(q, v, V0, 0.0, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10],
                  c[11], c[12], c[13], c[14], c[15], out)

    @njit
    def loop_jacobian(k, q, v, c):
        s = 0.0
        for _ in range(k):
            _, _, hess = kernels.assemble_energy(q, 1.0, -0.5 * V0 * V0, True, c[0], c[1], c[2], c[3], c[4],
                                                 c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12], c[15])
            _, b, d = kernels.assemble_viscous(q, v, c[13], c[0], c[1], c[2], c[3], c[4], c[5], c[7], c[15])
            s += hess[3, 0] + b[3, 0] + d[3, 0]
        return s

    @njit
    def loop_lu(k, ab, W, piv, b):
        for _ in range(k):
            band_lu(ab, W, piv)
            band_lu_solve(W, piv, b)

    W, piv, b = np.empty((model.N, 10)), np.empty(model.N, dtype=np.int64), np.ones(model.N)
    result = {}
    for name, fn, args in (("residual f(q, v)", loop_force, (q, v, c, out)),
                           ("Jacobian (energy Hessian + viscous)", loop_jacobian, (q, v, c)),
                           ("band LU + solve", loop_lu, (it._views.mass_ab, W, piv, b))):
        fn(1, *args)
        t0 = time.perf_counter()
        fn(steps * 10, *args)
        result[name] = (time.perf_counter() - t0) / (steps * 10) * 1e6
    s0 = it.state.stats.copy()
    for k in range(steps):
        it.step(H, V0 + VA * math.sin(2 * math.pi * F * k * H))
    per = (it.state.stats - s0) / steps
    return result, per


def main(argv=None):
    parser = argparse.ArgumentParser(description="us per doStep of the conedea FMUs at 48 kHz")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--elements", type=int, nargs="+", default=[5, 50])
    args = parser.parse_args(argv)
    import build_fmu

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.elements:
            paths = {p.stem: p for p in build_fmu.build(elements=n, out=Path(tmp) / f"n{n}")}
            st, ex, ip, ke, sub = bench_dea(paths["ConeDEADynamics"], n, args.steps, args.runs)
            rows.append((f"DEA n={n}", st, ex, ip, f"kernel {ke:.1f} us, {sub:.2f} substeps/step"))
            st, ex, ip = bench_radiator(paths["ConeDEARadiator"], n, args.steps, args.runs)
            rows.append((f"radiator n={n}", st, ex, ip, ""))
        st, ex, ip = bench_driver(paths["ConeDEADriverSine"], args.steps, args.runs)
        rows.append(("driver sine", st, ex, ip, ""))
    print(f"{'FMU':<16}{'doStep us':>11}{'exchange us':>13}{'in-process us':>15}{'doStep/in-proc':>16}  notes")
    for name, st, ex, ip, note in rows:
        print(f"{name:<16}{st:>11.1f}{ex:>13.1f}{ip:>15.1f}{st / ip:>16.2f}  {note}")
    print()
    for n in args.elements:
        pieces, per = breakdown(n)
        text = ", ".join(f"{k} {v:.2f} us" for k, v in pieces.items())
        print(f"DEA n={n} pieces: {text}; per 48 kHz step: {per[0]:.2f} internal steps, "
              f"{per[2]:.2f} Newton iterations, {per[3]:.2f} Jacobians")


if __name__ == "__main__":
    main()

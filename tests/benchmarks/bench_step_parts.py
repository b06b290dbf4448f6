"""What one 48 kHz communication step of the compiled physics costs, piece by piece, timed in compiled
loops (numba code is invisible to Python profilers; not collected by pytest).

    PYTHONPATH=fmu_src:system python tests/benchmarks/bench_step_parts.py [--elements 5 40] [--runs 7]
        [--steps 4800] [--rtol 1e-5]

The drive is ``bench_play``'s (a full-scale 1 kHz sine through the sqrt mapping, 1.5 kV +- 600 V), the
block ``conedea_plant.fused.FusedSpeaker`` at play's settings (esdirk3, h_max 1 ms, ``--rtol``). Each
run starts from the same state (a copy, after one warm-up pass of ``--steps`` steps so that the
Newton factor and the step size have settled) and times, in compiled loops over the same ``--steps``
voltages:

- ``speaker_step``: :func:`conedea_plant.fused.speaker_step` (radiator, DEA step, outputs), as the
  fused FMU's compiled doStep calls it;
- ``integrator.step``: :func:`conedea_plant.integrator.step` alone (advance and the tension check);
- ``update_outputs``, ``radiate``: the outputs of the new state, and the radiator's sample and sum
  (``_radiate``: ``sample_sources`` and ``push_and_evaluate``);
- single calls at the settled state: ``force`` (Eq. 10's right-hand side), ``band solve`` (one
  solve with the Newton factor), ``newton_matrix`` (a Jacobian and its LU), ``state_views``, the
  tension check (``nodes_from_q`` + ``least_stress``), ``geometry_code``.

Printed: the median over ``--runs`` runs of the CPU time (``time.process_time``) per step or call [us],
the runs interleaved piece by piece so that a change of the machine's load touches all alike, and
the integrator's counts per step (accepted and rejected internal steps, Newton iterations, Newton
matrices) from its ``stats`` segment; the load average before and after.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RATE = 48000
V0, VA, F = 1500.0, 600.0, 1000.0


def _kernels():
    """The compiled loops (built after the tree is on the path)."""
    from numba import njit

    from conedea_plant import layout as lay
    from conedea_plant.banded import band_lu_solve
    from conedea_plant.fused import _radiate, speaker_step
    from conedea_plant.integrator import (geometry_code, newton_matrix, plant_constants, state_views, step,
                                          update_outputs)
    from conedea_plant.dynamics import force
    from conedea_plant.elements import least_stress
    from conedea_plant.kernels import nodes_from_q

    @njit
    def loop_speaker(fb, ib, rfb, rib, arrival, value, volts, h):
        bad = 0
        for k in range(volts.shape[0]):
            part, code, info, p = speaker_step(fb, ib, rfb, rib, arrival, value, k * h, h, volts[k], 0.0)
            bad += part
        return bad

    @njit
    def loop_step(fb, ib, volts, h):
        bad = 0
        for k in range(volts.shape[0]):
            status, info = step(fb, ib, h, volts[k], 0.0)
            bad += status
        return bad

    @njit
    def loop_outputs(fb, ib, volts, h):
        for k in range(volts.shape[0]):
            update_outputs(fb, ib, volts[k], h)

    @njit
    def loop_radiate(fb, ib, rfb, rib, arrival, value, volts, h):
        bad = 0
        for k in range(volts.shape[0]):
            status, p, last = _radiate(fb, ib, rfb, rib, arrival, value, k * h, h)
            bad += status
        return bad

    @njit
    def loop_force(fb, ib, calls, V):
        st = state_views(fb, ib)
        c = plant_constants(st)
        out = np.empty(st.q.shape[0])
        acc = 0.0
        for k in range(calls):
            force(st.q, st.v, V + 1e-9 * k, 0.0, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9],
                  c[10], c[11], c[12], c[13], c[14], c[15], out)
            acc += out[0]
        return acc

    @njit
    def loop_solve(fb, ib, calls):
        st = state_views(fb, ib)
        b = np.empty(st.q.shape[0])
        acc = 0.0
        for k in range(calls):
            for j in range(b.shape[0]):
                b[j] = st.a[j] + k
            band_lu_solve(st.W, st.piv, b)
            acc += b[0]
        return acc

    @njit
    def loop_newton_matrix(fb, ib, calls, V):
        st = state_views(fb, ib)
        c = plant_constants(st)
        N = st.q.shape[0]
        newton_ab = np.empty((7, N))
        W, piv = np.empty_like(st.W), np.empty_like(st.piv)
        dfdq, jac, stats = np.empty_like(st.dfdq), np.empty(2), np.zeros(5)
        hg = st.A[1, 1] / RATE
        for k in range(calls):
            newton_matrix(c, st.q, st.v, V, hg, st.mass_ab, W, piv, dfdq, jac, stats, newton_ab, st.Md, st.Wd,
                          st.pivd)
        return W[0, 0]

    @njit
    def loop_views(fb, ib, calls):
        acc = 0.0
        for k in range(calls):
            st = state_views(fb, ib)
            acc += st.q[k % 3]
        return acc

    @njit
    def loop_tension(fb, ib, calls, V):
        st = state_views(fb, ib)
        sc = st.sc
        acc = 0.0
        for k in range(calls):
            r, z = nodes_from_q(st.q, st.n, sc[lay.R_O], sc[lay.R_I])
            s, e, d = least_stress(r, z, V, st.H, st.Sig, sc[lay.LAMBDA_P], sc[lay.C10], sc[lay.C20], sc[lay.C30],
                                   sc[lay.EPS_T0])
            acc += s
        return acc

    @njit
    def loop_geometry(fb, ib, calls):
        st = state_views(fb, ib)
        sc = st.sc
        acc = 0
        for k in range(calls):
            acc += geometry_code(st.q, st.n, sc[lay.R_O], sc[lay.R_I])
        return acc

    return dict(loop_speaker=loop_speaker, loop_step=loop_step, loop_outputs=loop_outputs,
                loop_radiate=loop_radiate, loop_force=loop_force, loop_solve=loop_solve,
                loop_newton_matrix=loop_newton_matrix, loop_views=loop_views, loop_tension=loop_tension,
                loop_geometry=loop_geometry)


def setup(elements: int, steps: int, rtol: float):
    """The fused block after one warm-up pass of ``steps`` steps, and the next ``steps`` voltages."""
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.fused import FusedSpeaker
    from conedea_plant.integrator import DeaIntegrator
    from conedea_plant.statics import equilibrium

    p = default_parameters().replace(n=elements)
    model = ConeDEA(p)
    t = np.arange(2 * steps + 1) / RATE
    volts = np.sqrt(V0 ** 2 + VA ** 2 + 2 * V0 * VA * np.sin(2 * np.pi * F * t))
    eq = equilibrium(model, float(volts[0]))
    sp = FusedSpeaker(DeaIntegrator(model, eq.q, rtol=rtol, h_max=1e-3, method="esdirk3"),
                      p.h_r, p.rho0, p.c0, False, p.r_i, V=float(volts[0]))
    h = 1.0 / RATE
    for k in range(steps):
        sp.step(k * h, h, float(volts[k + 1]))
    return sp, volts[steps + 1:2 * steps + 1].copy()


def measure(elements: int, steps: int, rtol: float, runs: int, K: dict) -> dict:
    """Medians over ``runs`` of every piece's CPU time [us per step or call], and the counts per step."""
    from conedea_plant import layout as lay

    sp, volts = setup(elements, steps, rtol)
    h = 1.0 / RATE
    fb0, ib0, rfb0, rib0 = sp.fb.copy(), sp.ib.copy(), sp.rfb.copy(), sp.rib.copy()
    ns = sp.n_sources
    o = ib0[lay.FLOAT_OFFSETS + lay.SSTATS]
    calls = 20000
    V = float(volts[0])

    def fresh():
        arrival, value = np.zeros((steps + 1, ns)), np.zeros((steps + 1, ns))
        rfb, rib = rfb0.copy(), rib0.copy()  # the radiator's packed state, empty (streaming.StreamingRadiator)
        rfb[0], rib[0], rib[4:4 + ns] = -np.inf, 0, -1  # last time, count, cursors
        return fb0.copy(), ib0.copy(), rfb, rib, arrival, value

    def timed(fn, *args, per=steps):
        c0 = time.process_time()
        bad = fn(*args)
        dt = (time.process_time() - c0) / per * 1e6
        return dt, bad

    pieces = {
        "speaker_step": lambda: timed(K["loop_speaker"], *fresh(), volts, h),
        "integrator.step": lambda: timed(K["loop_step"], fb0.copy(), ib0.copy(), volts, h),
        "update_outputs": lambda: timed(K["loop_outputs"], fb0.copy(), ib0.copy(), volts, h),
        "radiate": lambda: timed(K["loop_radiate"], *fresh(), volts, h),
        "force (a call)": lambda: timed(K["loop_force"], fb0, ib0, calls, V, per=calls),
        "band solve (a call)": lambda: timed(K["loop_solve"], fb0, ib0, calls, per=calls),
        "newton_matrix (a call)": lambda: timed(K["loop_newton_matrix"], fb0, ib0, calls // 10, V, per=calls // 10),
        "state_views (a call)": lambda: timed(K["loop_views"], fb0, ib0, calls, per=calls),
        "tension check (a call)": lambda: timed(K["loop_tension"], fb0, ib0, calls, V, per=calls),
        "geometry_code (a call)": lambda: timed(K["loop_geometry"], fb0, ib0, calls, per=calls),
    }
    for fn in pieces.values():  # compile
        fn()
    times = {k: [] for k in pieces}
    for _ in range(runs):
        for k, fn in pieces.items():
            dt, bad = fn()
            if bad and k in ("speaker_step", "integrator.step", "radiate"):
                raise SystemExit(f"{k} failed in the benchmark ({bad})")
            times[k].append(dt)
    fb = fb0.copy()
    K["loop_step"](fb, ib0.copy(), volts, h)
    counts = (fb[o:o + 4] - fb0[o:o + 4]) / steps
    return {k: statistics.median(v) for k, v in times.items()}, counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--elements", type=int, nargs="+", default=[5, 40])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--steps", type=int, default=4800)
    ap.add_argument("--rtol", type=float, default=1e-5)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    K = _kernels()
    results = {n: measure(n, args.steps, args.rtol, args.runs, K) for n in args.elements}
    print(f"compiled loops, {RATE} Hz, {args.steps} steps of the 1 kHz sine drive, rtol {args.rtol:g}, esdirk3; "
          f"CPU us, medians of {args.runs} runs; load average {load:.2f} before, {os.getloadavg()[0]:.2f} after")
    print(f"{'piece':26s}" + "".join(f"{'n = ' + str(n):>12s}" for n in args.elements))
    for k in results[args.elements[0]][0]:
        print(f"{k:26s}" + "".join(f"{results[n][0][k]:12.3f}" for n in args.elements))
    for i, label in enumerate(("accepted / step", "rejected / step", "Newton it / step", "Newton mat / step")):
        print(f"{label:26s}" + "".join(f"{results[n][1][i]:12.4f}" for n in args.elements))


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "system"))
    sys.path.insert(0, str(ROOT / "fmu_src"))
    main()

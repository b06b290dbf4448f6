"""What one 48 kHz communication step of the fused block costs inside the compiled integrator: internal
steps (accepted, rejected), Newton iterations and Newton-matrix evaluations (each a Jacobian and its
factorisation) per communication step, the CPU time per step, and the pressure's error against a
tight-tolerance run (not collected by pytest).

    PYTHONPATH=fmu_src:system python tests/benchmarks/bench_integrator_steps.py [--seconds 0.2]
        [--runs 5] [--elements 5] [--rtol 1e-5 ...] [--reference-rtol 1e-9] [--against DIR]

The drive is ``bench_play``'s (a full-scale 1 kHz sine, sqrt mapping about 1.5 kV, 600 V), the block
``conedea_plant.fused.FusedSpeaker`` at play's settings (esdirk3, h_max 1 ms). The counts come from
the integrator's ``stats`` segment. The error: the RMS of the pressure's difference from the run at
``--reference-rtol`` (of the same tree) over the RMS pressure. ``--against DIR``: another checkout
(for example a worktree of the previous commit) measured in alternation with this one, each run in a
subprocess of its own (own NUMBA_CACHE_DIR), medians of ``--runs``; the line ``change`` is then the
RMS of the two trees' pressure difference over the RMS pressure, at each rtol.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RATE = 48000
V0, VA, F = 1500.0, 600.0, 1000.0


def measure(elements: int, seconds: float, rtol: float, out: str) -> dict:
    """One run of the fused block in this process (after a warm-up run); the pressure saved to ``out``."""
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.fused import FusedSpeaker
    from conedea_plant.integrator import DeaIntegrator, state_views
    from conedea_plant.statics import equilibrium

    p = default_parameters().replace(n=elements)
    model = ConeDEA(p)
    t = np.arange(int(round(seconds * RATE))) / RATE
    volts = np.sqrt(V0 ** 2 + VA ** 2 + 2 * V0 * VA * np.sin(2 * np.pi * F * t))
    eq = equilibrium(model, float(volts[0]))
    h = 1.0 / RATE

    def run():
        sp = FusedSpeaker(DeaIntegrator(model, eq.q, rtol=rtol, h_max=1e-3, method="esdirk3"),
                          p.h_r, p.rho0, p.c0, False, p.r_i, V=float(volts[0]))
        stats = state_views.py_func(sp.fb, sp.ib).stats
        ps = np.empty(t.size - 1)
        c0 = time.process_time()
        for k in range(t.size - 1):
            sp.step(k * h, h, float(volts[k + 1]))
            ps[k] = sp.p
        return (time.process_time() - c0) / (t.size - 1) * 1e6, stats[:4] / (t.size - 1), ps

    run()  # compiles, and the radiator's history grows once
    cpu, counts, ps = run()
    np.save(out, ps)
    return {"cpu_us": cpu, "accepted": counts[0], "rejected": counts[1], "newton": counts[2], "jacobians": counts[3]}


def child(tree: Path, elements: int, seconds: float, rtol: float, out: str) -> dict:
    env = dict(os.environ, PYTHONPATH=f"{tree / 'fmu_src'}{os.pathsep}{tree / 'system'}",
               NUMBA_CACHE_DIR=str(Path(os.environ.get("XDG_CACHE_HOME", tempfile.gettempdir()))
                                   / "bench_integrator_steps" / hashlib.sha1(str(tree.resolve()).encode()).hexdigest()[:12]))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(elements), str(seconds), repr(rtol), out]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        elements, seconds, rtol, out = int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
        print(json.dumps(measure(elements, seconds, rtol, out)))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=0.2)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--elements", type=int, default=5)
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-4, 1e-5, 1e-6])
    ap.add_argument("--reference-rtol", type=float, default=1e-9)
    ap.add_argument("--against", type=Path, default=None, help="another checkout, measured in alternation")
    args = ap.parse_args()
    trees = [("this", ROOT)] + ([("against", args.against)] if args.against else [])
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        ref = {}
        for label, tree in trees:
            child(tree, args.elements, args.seconds, args.reference_rtol, f"{tmp}/{label}_ref.npy")
            ref[label] = np.load(f"{tmp}/{label}_ref.npy")
        rows = {(label, r): [] for label, _ in trees for r in args.rtol}
        for _ in range(args.runs):
            for r in args.rtol:
                for label, tree in trees:
                    rows[label, r].append(child(tree, args.elements, args.seconds, r, f"{tmp}/{label}_{r:g}.npy"))
        print(f"fused block, n = {args.elements}, {RATE} Hz, {args.seconds:g} s of a 1 kHz sine, medians of "
              f"{args.runs} runs; load average {load:.2f} before, {os.getloadavg()[0]:.2f} after")
        print(f"{'tree':8s} {'rtol':>6s} {'CPU us/step':>12s} {'accepted':>9s} {'rejected':>9s} {'Newton it':>10s} "
              f"{'Jacobians':>10s} {'p error':>9s}   (per communication step)")
        rms = lambda x: float(np.sqrt(np.mean(np.square(x))))  # noqa: E731
        for r in args.rtol:
            for label, _ in trees:
                m = {k: statistics.median(row[k] for row in rows[label, r]) for k in rows[label, r][0]}
                p = np.load(f"{tmp}/{label}_{r:g}.npy")
                err = rms(p - ref[label]) / rms(ref[label])
                print(f"{label:8s} {r:6g} {m['cpu_us']:12.2f} {m['accepted']:9.3f} {m['rejected']:9.4f} "
                      f"{m['newton']:10.3f} {m['jacobians']:10.4f} {err:9.3g}")
            if args.against:
                a, b = np.load(f"{tmp}/this_{r:g}.npy"), np.load(f"{tmp}/against_{r:g}.npy")
                print(f"{'change':8s} {r:6g} {'':12s} RMS(this - against) / RMS(p) = {rms(a - b) / rms(ref['this']):.3g}")


if __name__ == "__main__":
    if sys.argv[1:2] != ["--child"]:  # a child imports the tree its PYTHONPATH names
        sys.path.insert(0, str(ROOT / "system"))
        sys.path.insert(0, str(ROOT / "fmu_src"))
    main()

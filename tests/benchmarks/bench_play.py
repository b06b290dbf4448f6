"""Real-time factor of ``conedea play`` at 48 kHz: the separate FMUs (driver -> DEA -> radiator, the
design's shape, ``--separate``) and the fused speaker FMU (the default), side by side in one run, each
with the FMUs' fast get/set paths and without them (``CONEDEA_FMU_FAST=0``: every value through its own
Python getter or setter, as pythonfmu does), beside the fused block stepped in-process without FMI
(not collected by pytest).

    PYTHONPATH=fmu_src:system python tests/benchmarks/bench_play.py [--seconds 0.5] [--runs 5] [--elements 5]
        [--rtol 1e-5] [--c-vs-python]

Each run plays the same WAV (a full-scale 1 kHz sine at 48 kHz, ``--seconds`` long) through
``conedea play`` (in this process, its ``--json`` result) once per configuration, the configurations
in turn within the run, so that a change of the machine's load touches them alike. Printed: the
median over the runs of the real-time factor (``play``'s ``real_time_factor``: the wall time of the
communication steps over the audio's duration; the start-up is not in it), of the microseconds per
step (wall, and the process's CPU time, ``stepping_cpu_s``, which other processes' load does not add
to), and of the ratio fast / per-variable of the real-time factor within each run; the load average
before and after.
The in-process lines: the separate FMUs' work (``StreamingRadiator.push``, ``DeaIntegrator.step`` and
its outputs) and ``conedea_plant.fused.FusedSpeaker`` (the fused FMU's compiled step), driven with
the same voltage at play's settings (sqrt mapping about 1.5 kV, 600 V at full scale, ``--rtol``:
play's default 1e-5, or what is given, which play then gets too).
``--c-vs-python``: instead of fast / per-variable, the master's C loop beside its Python loop
(``CONEDEA_C_STEPPER=1`` / ``0``, conedea.cosim.stepper), both with the fast get/set paths; the ratio
column is then C loop / Python loop.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import statistics
import sys
import tempfile
import time
import wave
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RATE = 48000
V0, VA, F = 1500.0, 600.0, 1000.0
#: (FMUs, fast get/set, the master's C loop: True, False, or None for as it is)
CONFIGS = [("separate", True, None), ("separate", False, None), ("fused", True, None), ("fused", False, None)]
C_VS_PYTHON = [("separate", True, True), ("separate", True, False), ("fused", True, True), ("fused", True, False)]


def write_wav(path: Path, seconds: float) -> np.ndarray:
    t = np.arange(int(round(seconds * RATE))) / RATE
    s = np.sin(2 * np.pi * F * t)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(RATE)
        w.writeframes((s * 32767).astype("<i2").tobytes())
    return s


@contextlib.contextmanager
def environment(**values):
    """The environment variables ``values`` (None: as they are) for the block."""
    old = {k: os.environ.get(k) for k in values}
    os.environ.update({k: v for k, v in values.items() if v is not None})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def play(wav: Path, out: Path, fmus: str, fast: bool, elements: int, rtol: float, c_loop: bool | None = None) -> dict:
    from conedea.cli.app import main

    argv = ["play", str(wav), str(out), "--elements", str(elements), "--rtol", repr(rtol), "--json"]
    argv += ["--separate"] if fmus == "separate" else []
    buf = io.StringIO()
    # read at each FMU's instantiation, and when the master's session opens
    with environment(CONEDEA_FMU_FAST="1" if fast else "0",
                     CONEDEA_C_STEPPER=None if c_loop is None else ("1" if c_loop else "0")), \
            contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    if code != 0:
        raise SystemExit(f"play {fmus} failed with status {code}")
    return json.loads(buf.getvalue())


def in_process(elements: int, samples: int, signal: np.ndarray, rtol: float) -> tuple[float, float]:
    """Wall and CPU time per step [us] of the fused block in-process (play's settings)."""
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.fused import FusedSpeaker
    from conedea_plant.integrator import DeaIntegrator
    from conedea_plant.statics import equilibrium

    p = default_parameters().replace(n=elements)
    model = ConeDEA(p)
    volts = np.sqrt(V0 ** 2 + VA ** 2 + 2 * V0 * VA * signal)  # the sqrt mapping
    eq = equilibrium(model, float(volts[0]))
    speaker = FusedSpeaker(DeaIntegrator(model, eq.q, rtol=rtol, h_max=1e-3, method="esdirk3"),
                           p.h_r, p.rho0, p.c0, False, p.r_i, V=float(volts[0]))
    h = 1.0 / RATE
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(samples - 1):
        speaker.step(k * h, h, float(volts[k + 1]))
    return ((time.perf_counter() - t0) / (samples - 1) * 1e6, (time.process_time() - c0) / (samples - 1) * 1e6)


def in_process_separate(elements: int, samples: int, signal: np.ndarray, rtol: float) -> tuple[float, float]:
    """The same for the separate chain's work in-process: the radiator takes the DEA's outputs at
    ``t_k`` (``StreamingRadiator.push``), then the DEA steps (``DeaIntegrator.step``, its plant and
    charge outputs), as the DEA and radiator FMUs do."""
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.integrator import DeaIntegrator, charge_outputs
    from conedea_plant.layout import fmu_outputs, output_size, radiator_inputs
    from conedea_plant.statics import equilibrium
    from conedea_plant.streaming import StreamingRadiator

    p = default_parameters().replace(n=elements)
    n, model = elements, ConeDEA(p)
    volts = np.sqrt(V0 ** 2 + VA ** 2 + 2 * V0 * VA * signal)
    integ = DeaIntegrator(model, equilibrium(model, float(volts[0])).q, rtol=rtol, h_max=1e-3, method="esdirk3")
    rad = StreamingRadiator(n, p.h_r, p.rho0, p.c0, False, p.r_i)
    y = np.zeros(output_size(n, charge=True))
    where = {name: i for name, i, _ in fmu_outputs(n)}
    take = np.array([where[name] for name, _ in radiator_inputs(n)])
    integ.plant_outputs(y)
    h = 1.0 / RATE
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(samples - 1):
        u = y[take]
        rad.push(k * h, (k + 1) * h, u[0:n], u[n:2 * n], u[2 * n:3 * n], u[3 * n:4 * n], u[4 * n], u[4 * n + 1])
        V = float(volts[k + 1])
        integ.step(h, V, 0.0)
        integ.plant_outputs(y)
        charge_outputs(y, n, V, h)
    return ((time.perf_counter() - t0) / (samples - 1) * 1e6, (time.process_time() - c0) / (samples - 1) * 1e6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=0.5)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--elements", type=int, default=5)
    ap.add_argument("--rtol", type=float, default=1e-5, help="the integrator's tolerance (play's default 1e-5)")
    ap.add_argument("--c-vs-python", action="store_true", help="the master's C loop beside its Python loop")
    args = ap.parse_args()
    configs = C_VS_PYTHON if args.c_vs_python else CONFIGS
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        wav = Path(tmp) / "sine.wav"
        signal = write_wav(wav, args.seconds)
        play(wav, Path(tmp) / "warm.wav", "separate", True, args.elements, args.rtol)  # builds the FMUs, compiles
        play(wav, Path(tmp) / "warm.wav", "fused", True, args.elements, args.rtol)
        rtf = {c: [] for c in configs}
        us = {c: [] for c in configs}
        cpu = {c: [] for c in configs}
        inproc, inproc_sep = [], []
        for _ in range(args.runs):
            for config in configs:
                res = play(wav, Path(tmp) / "out.wav", *config[:2], args.elements, args.rtol, config[2])
                rtf[config].append(res["real_time_factor"])
                us[config].append(res["stepping_s"] / res["samples"] * 1e6)
                cpu[config].append(res["stepping_cpu_s"] / res["samples"] * 1e6)
            inproc.append(in_process(args.elements, signal.size, signal, args.rtol))
            inproc_sep.append(in_process_separate(args.elements, signal.size, signal, args.rtol))
    load_after = os.getloadavg()
    med = statistics.median
    print(f"conedea play at {RATE} Hz, n = {args.elements}, rtol {args.rtol:g}, {args.seconds:g} s of a 1 kHz "
          f"sine (sqrt drive, 1.5 kV, 600 V), medians of {args.runs} runs; load average {load_before[0]:.2f} before, "
          f"{load_after[0]:.2f} after; {os.cpu_count()} CPUs")
    versus = "C loop / Python loop" if args.c_vs_python else "fast / per-variable"
    print(f"{'':34s} {'real-time factor':>17s} {'us/step':>9s} {'CPU us/step':>12s} {versus:>20s}")
    for n, config in enumerate(configs):
        fmus, fast, c_loop = config
        ratio = ""
        if n % 2 == 0:  # each first of a pair, against the second
            ratios = [a / b for a, b in zip(rtf[config], rtf[configs[n + 1]])]
            ratio = f"{med(ratios):.3f}"
        how = ("C loop" if c_loop else "Python loop") if args.c_vs_python else \
            ("fast get/set" if fast else "per-variable")
        label = f"{'--separate' if fmus == 'separate' else 'fused (default)'}, {how}"
        print(f"{label:34s} {med(rtf[config]):17.3f} {med(us[config]):9.2f} {med(cpu[config]):12.2f} "
              f"{ratio:>20s}")
    for label, rows in (("separate work in-process (no FMI)", inproc_sep), ("fused block in-process (no FMI)", inproc)):
        print(f"{label:34s} {med(w for w, _ in rows) * RATE / 1e6:17.3f} {med(w for w, _ in rows):9.2f} "
              f"{med(c for _, c in rows):12.2f}")


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "system"))
    sys.path.insert(0, str(ROOT / "fmu_src"))
    main()

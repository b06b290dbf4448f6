"""Benchmark: what the acoustic fidelity options of issue 15 cost and what they buy.

Not collected by pytest. Run with
    /work/venvs/acoustic/bin/python tests/benchmarks/bench_options.py [--quick] [--markdown]

For n = 5 and 40 elements at V0 = 1500 V, Va = 200 V (SPL) and 600 V (THD, sine drive, 400 Hz):
- a 1000-point SPL curve (20 Hz - 3 kHz, cold: linearisation, air load and solves; the equilibrium
  is shared) in vacuo (the paper), with air loading, and off the axis (theta = 45 deg, the
  directivity kernel) -- medians of several runs measured side by side in one process;
- one THD point by harmonic balance (16 harmonics) in vacuo and with air loading;
- the trade: how far the SPL moves (largest |dSPL| over the band) and the mode frequencies (modes
  1-6, relative change), and the THD in both cases.
Prints a table (``--markdown``: the table of docs/options.md). The machine may be shared: quote ratios.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from conedea.analysis.directivity import directivity
from conedea.analysis.distortion import thd_periodic
from conedea.analysis.linear import LinearPlant
from conedea_plant import ConeDEA, default_parameters
from conedea_plant.air_loading import modes_in_air
from conedea_plant.directivity import pressure_kernel_at
from conedea_plant.linear import linearize, modes
from conedea_plant.radiator import spl

FREQS = np.geomspace(20.0, 3000.0, 1000)
BIAS, AMPLITUDE, THD_AMPLITUDE, THD_FREQUENCY = 1500.0, 200.0, 600.0, 400.0


def median_time(fn, runs: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def spl_off_axis(plant: LinearPlant, theta: float) -> np.ndarray:
    omega = 2 * np.pi * FREQS
    dq = plant.node_response(omega)[:, :, 0]
    P = pressure_kernel_at(plant.model, plant.q0, omega, theta)
    return spl(np.abs(np.einsum("fi,fi->f", P, dq)) * AMPLITUDE)


def measure(n: int, runs: int) -> dict:
    params = default_parameters().replace(n=n)
    model = ConeDEA(params)
    eq = linearize(model, BIAS).equilibrium
    row = {"n": n}

    def curve(air):
        plant = LinearPlant(linearize(model, BIAS, start=eq), air_loading=air)
        return plant, plant.spl_curve(FREQS, AMPLITUDE)

    row["spl_s"], (p0, c0) = median_time(lambda: curve(False), runs)
    row["spl_air_s"], (p1, c1) = median_time(lambda: curve(True), runs)
    row["spl_theta_s"], s45 = median_time(lambda: spl_off_axis(LinearPlant(linearize(model, BIAS, start=eq)), np.pi / 4),
                                          runs)
    row["dspl_air_db"] = float(np.max(np.abs(c1.spl_db - c0.spl_db)))
    row["dspl_theta_db"] = float(np.max(np.abs(s45 - c0.spl_db)))
    vac = modes(p0.lin, count=6).frequencies_hz
    wet = modes_in_air(p1.lin, p1.air, count=6).frequencies_hz
    row["mode_change"] = (wet / vac - 1.0).tolist()
    row["modes_vacuo_hz"], row["modes_air_hz"] = vac.tolist(), wet.tolist()
    thd_runs = max(1, runs // 2)
    row["thd_s"], t0 = median_time(lambda: thd_periodic(params, BIAS, THD_AMPLITUDE, THD_FREQUENCY), thd_runs)
    row["thd_air_s"], t1 = median_time(lambda: thd_periodic(params, BIAS, THD_AMPLITUDE, THD_FREQUENCY,
                                                            air_loading=True), thd_runs)
    row["thd"], row["thd_air"] = t0.thd, t1.thd
    di = directivity(p0, [1000.0, 3000.0], [0.0], AMPLITUDE, index_points=0)
    row["di_db"] = di.directivity_index_db.tolist()
    return row


def table(rows: list[dict]) -> str:
    lines = ["| n | option | 1000-point SPL curve [s] | ratio | THD point [s] | ratio | what moves |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        modes = ", ".join(f"{100 * x:+.1f}" for x in r["mode_change"])
        lines.append(f"| {r['n']} | none (the paper) | {r['spl_s']:.3f} | 1 | {r['thd_s']:.2f} | 1 | "
                     f"THD {100 * r['thd']:.2f} % |")
        lines.append(f"| {r['n']} | air_loading | {r['spl_air_s']:.3f} | {r['spl_air_s'] / r['spl_s']:.1f} | "
                     f"{r['thd_air_s']:.2f} | {r['thd_air_s'] / r['thd_s']:.1f} | SPL up to {r['dspl_air_db']:.1f} dB; "
                     f"modes 1-6 {modes} %; THD {100 * r['thd_air']:.2f} % |")
        lines.append(f"| {r['n']} | directivity, theta = 45 deg | {r['spl_theta_s']:.3f} | "
                     f"{r['spl_theta_s'] / r['spl_s']:.1f} | - | - | SPL up to {r['dspl_theta_db']:.1f} dB below the axis; "
                     f"DI {r['di_db'][0]:.1f} / {r['di_db'][1]:.1f} dB at 1 / 3 kHz |")
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    quick = "--quick" in argv
    # compile the numba kernels (banded harmonic balance, collocated forces) before any timing
    thd_periodic(default_parameters(), BIAS, THD_AMPLITUDE, THD_FREQUENCY, harmonics_count=4)
    rows = []
    for n in ((5,) if quick else (5, 40)):
        rows.append(measure(n, 3 if quick or n > 5 else 5))
        print(f"n = {n}: {rows[-1]}", file=sys.stderr, flush=True)
    print(table(rows))


if __name__ == "__main__":
    main(sys.argv[1:])

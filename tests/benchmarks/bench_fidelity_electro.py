"""Benchmark of the fidelity choices of issue 15 items 2, 4, 5 (electrode RC line, breakdown margin,
three-dimensional modes): what each costs and how far it moves the results.

Prints, side by side in one run (medians of --repeats):
- a 1000-point SPL curve (20 Hz - 20 kHz) at V0 = 1.5 kV, Va = 200 V, n = 5 and 40: the paper's ideal
  source against R_sq = 100 kOhm/sq and 1 MOhm/sq (the RC line), and the SPL they lose at 1, 3, 10 kHz;
  the charging times of the line and the mean power drawn per V^2 of amplitude at 1 and 10 kHz;
- one THD point (400 Hz, Va = 600 V) at n = 5 and 40 with and without the breakdown margin's peak field
  over the period (the RC line is not in the periodic solver);
- the SPL loss of 100 kOhm/sq at 300 Hz - 3 kHz against n (its convergence);
- the modes of order m = 0 (the paper's), 1 and 2 at n = 5 and 40 (the three-dimensional modes are new
  modes, so nothing moves; their lowest frequencies are printed).

Run:  python tests/benchmarks/bench_fidelity_electro.py [--repeats 3]
Single-threaded BLAS (set here before numpy loads).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import warnings  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from conedea.analysis.linear import LinearPlant  # noqa: E402
from conedea_plant import ConeDEA, default_parameters  # noqa: E402
from conedea_plant.circumferential import order_modes  # noqa: E402
from conedea_plant.linear import linearize, modes  # noqa: E402
from conedea_plant.periodic import periodic_steady_state  # noqa: E402

F = np.geomspace(20.0, 20000.0, 1000)
PROBES = (1000.0, 3000.0, 10000.0)


def median_time(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def spl_part(repeats: int) -> None:
    print("SPL curve, 1000 points 20 Hz - 20 kHz, V0 = 1.5 kV, Va = 200 V (linearisation included)")
    print("   n   R_sq [ohm/sq]   time [s]   ratio   SPL loss at 1 / 3 / 10 kHz [dB]   "
          "slowest tau [us]   99 % charge [us]   power/Va^2 at 1, 10 kHz [uW/V^2]")
    for n in (5, 40):
        base_t, base = None, None
        for R_sq in (0.0, 1e5, 1e6):
            params = default_parameters().replace(n=n, R_sq=R_sq)
            model = ConeDEA(params)

            def run():
                plant = LinearPlant.at_bias(model, 1500.0)
                return plant, plant.spl_curve(F, 200.0).spl_db

            t, (plant, spl) = median_time(run, repeats)
            if base is None:
                base_t, base = t, spl
            loss = [float(np.interp(f, F, base - spl)) for f in PROBES]
            Y = plant.admittance_response(np.array([1000.0, 10000.0])).frdata[0, 0]
            power = 0.5 * Y.real * 1e6
            line = plant.electrode_line
            tau = "-" if line is None else f"{line.time_constants()[0] * 1e6:.1f}"
            t99 = "-" if line is None else f"{line.charging_time(0.99) * 1e6:.1f}"
            print(f"{n:4d}   {R_sq:13.3g}   {t:8.3f}   {t / base_t:5.1f}   "
                  f"{loss[0]:6.3f} / {loss[1]:6.3f} / {loss[2]:6.3f}          {tau:>8}          {t99:>8}"
                  f"        {power[0]:.4g}, {power[1]:.4g}")


def loss_convergence() -> None:
    print("\nSPL loss of R_sq = 100 kOhm/sq against n [dB], V0 = 1.5 kV")
    probes = np.array([300.0, 700.0, 1000.0, 2000.0, 3000.0])
    print("   n   " + "  ".join(f"{f:7.0f} Hz" for f in probes))
    for n in (10, 20, 40, 80):
        ideal, lossy = (LinearPlant.at_bias(ConeDEA(default_parameters().replace(n=n, R_sq=R)), 1500.0)
                        .spl_curve(probes, 200.0).spl_db for R in (0.0, 1e5))
        print(f"{n:4d}   " + "  ".join(f"{d:10.3f}" for d in ideal - lossy))


def thd_part(repeats: int) -> None:
    print("\nTHD point, 400 Hz, V0 = 1.5 kV, Va = 600 V, 16 harmonics: the peak field over the period")
    print("   n   periodic solve [s]   + peak field [s]   ratio   peak field [kV/mm]")
    f = 400.0
    volts = lambda t: 1500.0 + 600.0 * np.sin(2 * np.pi * f * t)  # noqa: E731
    for n in (5, 40):
        model = ConeDEA(default_parameters().replace(n=n))
        t_sol, sol = median_time(lambda: periodic_steady_state(model, volts, f), repeats)
        t_peak, (peak, _, _) = median_time(sol.peak_field, repeats)
        print(f"{n:4d}   {t_sol:18.3f}   {t_peak:16.4f}   {(t_sol + t_peak) / t_sol:5.2f}   {peak / 1e6:10.2f}")


def modes_part(repeats: int) -> None:
    print("\nModes at V0 = 1.5 kV (linearisation excluded): order m = 0 (Eq. 19), 1, 2")
    print("   n   m   time [s]   lowest frequencies [Hz] (kinds)")
    for n in (5, 40):
        model = ConeDEA(default_parameters().replace(n=n))
        lin = linearize(model, 1500.0)
        q0 = lin.equilibrium.q
        for m in (0, 1, 2):
            fn = (lambda: modes(lin, count=4)) if m == 0 else (lambda m=m: order_modes(model, q0, 1500.0, m, count=4))
            t, md = median_time(fn, repeats)
            shown = ", ".join(f"{f:.1f} ({k})" for f, k in zip(md.frequencies_hz[:4], md.kinds[:4]))
            print(f"{n:4d}   {m}   {t:8.4f}   {shown}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # above the n-element model's highest mode (the warning is the CLI's)
    LinearPlant.at_bias(ConeDEA(default_parameters().replace(R_sq=1e5)), 1500.0).spl_curve(F[:10], 200.0)  # warm-up
    spl_part(args.repeats)
    loss_convergence()
    thd_part(args.repeats)
    modes_part(args.repeats)


if __name__ == "__main__":
    main()

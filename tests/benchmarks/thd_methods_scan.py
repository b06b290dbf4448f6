"""The two THD methods side by side over frequency (Table 1, n = 5, sine, 1.5 kV + 600 V), and what the
DEA's acceleration output did to the co-simulation before it carried the step's mean.

Columns: the fundamental P_1 and the THD of the periodic solver (harmonic balance); their relative
differences for the FMU co-simulation (``thd --method cosim``, 48 kHz, steady state detected); and for
the same chain run in process (DEA integrator -> streaming radiator, Gauss-Seidel: the radiator hears
the DEA's sample of ``t_k`` at ``t_{k+1}``, the DEA steps with ``V(t_{k+1})`` held; 0.25 s) once with the
mean acceleration over each step (what the DEA FMU outputs) and once with the end value
``a(t_{k+1}^-)`` (what it output before; conedea_plant.dynamics.output_acceleration). With
``--reference``: the plain Radau integration of tests/test_thd_reference.py as well (~20 s a point).

Run:  python tests/benchmarks/thd_methods_scan.py [--freqs 50,75,100,125,150,200,300,400] [--reference]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from conedea.analysis.distortion import thd_periodic
from conedea.analysis.distortion_cosim import thd_cosim
from conedea_plant import ConeDEA, default_parameters
from conedea_plant.distortion import harmonics
from conedea_plant.integrator import DeaIntegrator
from conedea_plant.statics import equilibrium
from conedea_plant.streaming import StreamingRadiator

V0, VA, RATE = 1500.0, 600.0, 48000.0


def in_process(model, f: float, end_values: bool, settle: float = 0.25):
    """Harmonics of the last period of the in-process chain (module docstring)."""
    p, n = model.params, model.n
    m = int(round(RATE / f))
    h = 1.0 / (f * m)
    it = DeaIntegrator(model, equilibrium(model, V0).q, rtol=1e-7, h_max=1e-3)
    rad = StreamingRadiator(n, p.h_r, p.rho0, p.c0)
    out = it.outputs(0.0)
    periods = int(np.ceil(settle * f)) + 1
    t_out, pressure = [], []
    for k in range(periods * m):
        t = k * h
        _, pk = rad.push(t, t + h, out["normal_acceleration"], out["area"], out["r_mid"], out["z_mid"])
        it.step(h, V0 + VA * np.sin(2 * np.pi * f * (t + h)))
        out = it.outputs(0.0 if end_values else h)
        t_out.append(t + h)
        pressure.append(pk)
    return harmonics(np.array(t_out[-m:]), np.array(pressure[-m:]), f, 10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--freqs", default="50,75,100,125,150,200,300,400")
    ap.add_argument("--reference", action="store_true")
    args = ap.parse_args()
    params = default_parameters()
    model = ConeDEA(params)
    if args.reference:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        from test_thd_reference import reference
    print("| f [Hz] | P1 periodic [Pa] | THD periodic | cosim FMU: dP1, dTHD | in process, mean a: dP1, dTHD | "
          "in process, end value a: dP1, dTHD | cosim periods |"
          + (" reference: dP1, dTHD of periodic |" if args.reference else ""))
    print("|---" * (8 if args.reference else 7) + "|")
    for f in (float(x) for x in args.freqs.split(",")):
        a = thd_periodic(params, V0, VA, f)
        b = thd_cosim(params, V0, VA, f)
        rel = lambda P1, thd: f"{P1 / a.harmonics_pa[0] - 1:+.1e}, {thd / a.thd - 1:+.1e}"  # noqa: E731
        mean = in_process(model, f, False)
        end = in_process(model, f, True)
        row = (f"| {f:g} | {a.harmonics_pa[0]:.5g} | {a.thd:.5g} | {rel(b.harmonics_pa[0], b.thd)} | "
               f"{rel(mean.amplitudes[0], mean.thd)} | {rel(end.amplitudes[0], end.thd)} | {b.settings['periods']} |")
        if args.reference:
            P, thd = reference(model, f)
            row += f" {a.harmonics_pa[0] / P[0] - 1:+.1e}, {a.thd / thd - 1:+.1e} |"
        print(row, flush=True)


if __name__ == "__main__":
    main()

"""The directivity in the time domain against the frequency domain (issue 15, item 3), the figures of
docs/options.md: the sine steady state of the in-process chain (DEA integrator + streaming radiator at
the angle theta, the disc radiating) and of the fused block (``FusedSpeaker``, what the fused FMU runs)
against ``conedea directivity``'s SPL (linear analysis) at the same frequency, at V0 = 1.5 kV, a 5 V
amplitude, 48 kHz, rtol 1e-6, n = 5.

    python tests/benchmarks/directivity_time_domain.py [--freqs 400,1000,3000] [--angles 0,30,60,90]

Prints per frequency and angle: the SPL of both time-domain paths (the fundamental fitted over the last
20 periods of 0.15 s), the frequency-domain SPL, their difference, and the largest difference between the
two time-domain paths' pressures (they run the same kernels: round-off).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from conedea.analysis.directivity import directivity
from conedea.analysis.linear import LinearPlant
from conedea_plant import ConeDEA, default_parameters, drives
from conedea_plant.elements import P_REF
from conedea_plant.fused import FusedSpeaker
from conedea_plant.integrator import DeaIntegrator, output_size
from conedea_plant.statics import equilibrium
from conedea_plant.streaming import StreamingRadiator

H, V0, VA, T = 1.0 / 48000.0, 1500.0, 5.0, 0.15


def run(model, q0, f, theta):
    """Pressures (steps,) of the separate in-process chain and of the fused block."""
    p = model.params
    n, steps = model.n, int(round(T / H))
    it = DeaIntegrator(model, q0, rtol=1e-6, method="esdirk3")
    speaker = FusedSpeaker(it, p.h_r, p.rho0, p.c0, disc=True, disc_radius=p.r_i, V=V0, theta=theta)
    radiator = StreamingRadiator(n, p.h_r, p.rho0, p.c0, disc=True, disc_radius=p.r_i, theta=theta)
    y = np.empty(output_size(n))
    it.plant_outputs(y)
    e0 = 4 * n
    sep, fused = np.empty(steps), np.empty(steps)
    for k in range(steps):
        t = k * H
        V = drives.sine(t, V0, VA, f)
        status, sep[k] = radiator.push(t, t + H, y[0:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:4 * n],
                                       y[e0 + (n + 1) + n], y[e0 + 3 * (n + 1) + n])  # z_disc, v_disc
        assert status == 0
        it.step(H, V)
        it.plant_outputs(y)
        assert speaker.step(t, H, V)[0] is None
        fused[k] = speaker.p
    return sep, fused


def steady_spl(p, f):
    t = np.arange(1, p.size + 1) * H
    last = t > T - 20 / f
    w = 2 * math.pi * f
    X = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last]), np.ones(last.sum())])
    a, b, _ = np.linalg.lstsq(X, p[last], rcond=None)[0]
    return 20 * math.log10(abs(complex(a, b)) / math.sqrt(2) / P_REF)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--freqs", default="400,1000,3000")
    ap.add_argument("--angles", default="0,30,60,90")
    args = ap.parse_args()
    freqs = [float(x) for x in args.freqs.split(",")]
    angles = [float(x) for x in args.angles.split(",")]
    model = ConeDEA(default_parameters())
    q0 = equilibrium(model, V0).q
    ref = directivity(LinearPlant.at_bias(model, V0), freqs, angles, VA, disc=True, index_points=0).spl_db
    print("| f [Hz] | theta [deg] | time domain, separate [dB] | fused [dB] | frequency domain [dB] | "
          "difference [dB] | separate - fused, max [Pa] |")
    print("|---|---|---|---|---|---|---|")
    for i, f in enumerate(freqs):
        for j, deg in enumerate(angles):
            sep, fused = run(model, q0, f, math.radians(deg))
            a, b = steady_spl(sep, f), steady_spl(fused, f)
            print(f"| {f:g} | {deg:g} | {a:.3f} | {b:.3f} | {ref[i, j]:.3f} | {a - ref[i, j]:+.3f} | "
                  f"{np.max(np.abs(sep - fused)):.1e} |", flush=True)


if __name__ == "__main__":
    main()

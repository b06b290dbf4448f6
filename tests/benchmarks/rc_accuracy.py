"""The electrodes' RC line in the time domain against scipy's Radau on the voltage form (not collected
by pytest): the compiled integrator's error at the FMU's drive, for a comparison between two versions.

    python tests/benchmarks/rc_accuracy.py [--tree TREE] [--steps 480] [--rtol 1e-4 1e-6 1e-9]

48 kHz steps of a held 1 kHz sine of 600 V about 1500 V from the static equilibrium at 1500 V, n = 5,
esdirk3, ``R_sq`` = 1e5 ohm/sq and ``R_sq`` = 1e6 ohm/sq with ``R_s`` = 1 kOhm. The reference is
:func:`conedea_plant.electrodes.rc_rhs` (the element voltages as states, a formulation of its own)
by Radau (rtol 1e-11, atol 1e-14) over each held interval. Printed per case and ``rtol``: the largest
error of ``z_disc`` over the run and at its end (of the disc's swing), of the element voltages (of
the 600 V amplitude) and of the charge ``sum Q_k`` (of its swing), and the integrator's statistics.
``--tree``: the checkout to import (default: this one), to run an older version in its own process.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

H, V0, AMPLITUDE = 1.0 / 48000.0, 1500.0, 600.0
CASES = ((1e5, 0.0), (1e6, 1e3))


def drive(k: int) -> float:
    return V0 + AMPLITUDE * math.sin(2 * math.pi * 1000.0 * (k + 1) * H)


def reference(model, q0, steps: int) -> np.ndarray:
    from scipy.integrate import solve_ivp

    from conedea_plant.electrodes import rc_rhs

    x = np.concatenate([q0, np.zeros(model.N), np.full(model.n, V0)])
    rows = []
    for k in range(steps):
        Va = drive(k)
        x = solve_ivp(lambda t, y: rc_rhs(model, y, Va), (0.0, H), x, method="Radau", rtol=1e-11,
                      atol=1e-14).y[:, -1]
        rows.append(x.copy())
    return np.array(rows)


def errors(model, q0, ref: np.ndarray, rtol: float) -> str:
    from conedea_plant.electrodes import element_capacitance_gradients
    from conedea_plant.integrator import DeaIntegrator

    N = model.N
    it = DeaIntegrator(model, q0, rtol=rtol, V0=V0)
    z, V, Q = [], [], []
    for k in range(ref.shape[0]):
        it.step(H, drive(k))
        z.append(it.state.q[-1])
        V.append(it.state.V_el.copy())
        Q.append(it.state.Q_el.sum())
    Q_ref = np.array([element_capacitance_gradients(model, r[:N])[0] @ r[2 * N:] for r in ref])
    dz = (np.array(z) - ref[:, N - 1]) / np.ptp(ref[:, N - 1])
    eV = np.max(np.abs(np.array(V) - ref[:, 2 * N:])) / AMPLITUDE
    eQ = np.max(np.abs(np.array(Q) - Q_ref)) / np.ptp(Q_ref)
    s = it.state.stats
    return (f"z_disc {np.max(np.abs(dz)):.2e} (end {dz[-1]:.2e}), V_el {eV:.2e}, charge {eQ:.2e}; accepted "
            f"{s[0]:.0f}, rejected {s[1]:.0f}, Newton {s[2]:.0f}, factors {s[3]:.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tree", type=Path, default=None)
    ap.add_argument("--steps", type=int, default=480)
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-4, 1e-6, 1e-9])
    args = ap.parse_args()
    if args.tree is not None:
        tree = args.tree.resolve()
        sys.path[:0] = [str(tree / "fmu_src"), str(tree / "system")]
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.statics import equilibrium

    import conedea_plant
    print(f"{Path(conedea_plant.__file__).parent}: {args.steps} steps")
    for R_sq, R_s in CASES:
        model = ConeDEA(default_parameters().replace(n=5, R_sq=R_sq, R_s=R_s))
        q0 = equilibrium(model, V0).q
        ref = reference(model, q0, args.steps)
        for rtol in args.rtol:
            print(f"R_sq {R_sq:g}, R_s {R_s:g}, rtol {rtol:g}: {errors(model, q0, ref, rtol)}")


if __name__ == "__main__":
    main()

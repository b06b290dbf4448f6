"""The cost of every fidelity option beyond the paper (issue 15) beside the trade it buys: the table of
docs/accuracy.md ("Fidelity options: cost and trade").

    python tests/benchmarks/bench_options.py [--repeats 5] [--write]

At n = 5 and 40, V0 = 1.5 kV, each option alone against the paper's model, measured side by side in one
process (the runs of all options alternate within each repeat; medians over ``--repeats``):

- a 1000-point SPL curve (20 Hz - 3 kHz, Va = 200 V), cold: the linearisation and the solves (the
  equilibrium is shared); the trade: the largest |dSPL| over the band and the change of modes 1-6;
- one THD point (sine, Va = 600 V, 400 Hz, 16 harmonics) by the periodic solver; the trade: the THD;
- one communication step of the time domain (in-process fused speaker block: DEA step, outputs and
  radiator; 48 kHz, a 1 kHz sine of 600 V, rtol 1e-4, the FMU's default), CPU time; where the time domain
  has the option (``-`` where it refuses it).

Options: ``air_loading`` (the radiation impedance; its added mass in the time domain), ``R_sq = 100
kOhm/sq`` (the electrodes' RC line), ``disc_radiation``, the directivity at ``theta = 45 deg`` (the
membrane's rings; the disc off), the three-dimensional modes (orders m = 1, 2: new modes, not part of the
SPL curve or the THD; their cost is their eigensolve), the breakdown margin ``E_b`` (a check: the peak
field over the period is part of every THD point; in the time domain the FMUs' breakdown monitor
evaluates the element fields at the end of every step once ``E_b`` is set, which is what its column
adds). ``--write`` puts the table into docs/accuracy.md between its markers. Frequencies above the n = 5
model's highest mode warn in the CLI; here they are silenced.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from conedea.analysis.directivity import directivity  # noqa: E402
from conedea.analysis.distortion import thd_periodic  # noqa: E402
from conedea.analysis.linear import LinearPlant  # noqa: E402
from conedea_plant import ConeDEA, ConedeaError, default_parameters  # noqa: E402
from conedea_plant.air_loading import modes_in_air  # noqa: E402
from conedea_plant.circumferential import order_modes  # noqa: E402
from conedea_plant.directivity import pressure_kernel_at  # noqa: E402
from conedea_plant.fused import FusedSpeaker  # noqa: E402
from conedea_plant.integrator import DeaIntegrator  # noqa: E402
from conedea_plant.linear import linearize, modes  # noqa: E402
from conedea_plant.radiator import spl  # noqa: E402
from conedea_plant.statics import equilibrium  # noqa: E402

FREQS = np.geomspace(20.0, 3000.0, 1000)
BIAS, VA_SPL, VA_THD, F_THD = 1500.0, 200.0, 600.0, 400.0
H, F_STEP = 1.0 / 48000.0, 1000.0
OPTIONS = ("paper", "air_loading", "R_sq", "disc_radiation", "theta", "modes_3d", "E_b")
LABEL = {"paper": "none (the paper)", "air_loading": "air_loading", "R_sq": "R_sq = 1e5 ohm/sq",
         "disc_radiation": "disc_radiation", "theta": "directivity, theta = 45 deg",
         "modes_3d": "3-D modes (m = 1, 2)", "E_b": "breakdown margin E_b"}
ROOT = Path(__file__).resolve().parents[2]
BEGIN, END = "<!-- option-costs: begin (tests/benchmarks/bench_options.py --write) -->", "<!-- option-costs: end -->"


class Case:
    """One option at one n: how to compute its SPL curve, THD point and time-domain step."""

    def __init__(self, n: int, option: str):
        self.n, self.option = n, option
        self.params = default_parameters().replace(n=n, **({"R_sq": 1e5} if option == "R_sq" else {}),
                                                   **({"E_b": 1e8} if option == "E_b" else {}))
        self.model = ConeDEA(self.params)
        self.static = equilibrium(self.model, BIAS)
        self.eq = self.static.q
        self.plant = None

    # ------------------------------------------------------------------ the linear analysis
    def spl_curve(self):
        if self.option == "modes_3d":  # new modes: the SPL on the axis is the paper's; their eigensolve
            self.modes3d = [order_modes(self.model, self.eq, BIAS, m, count=4) for m in (1, 2)]
            return None
        plant = LinearPlant(linearize(self.model, BIAS, start=self.static), air_loading=self.option == "air_loading")
        self.plant = plant
        if self.option == "theta":
            omega = 2 * np.pi * FREQS
            dq = plant.node_response(omega)[:, :, 0]
            P = pressure_kernel_at(self.model, plant.q0, omega, math.pi / 4)
            return spl(np.abs(np.einsum("fi,fi->f", P, dq)) * VA_SPL)
        return plant.spl_curve(FREQS, VA_SPL, disc=self.option == "disc_radiation").spl_db

    def mode_frequencies(self):
        plant = self.plant or LinearPlant(linearize(self.model, BIAS, start=self.static))
        if self.option == "air_loading":
            return modes_in_air(plant.lin, plant.air, count=6).frequencies_hz
        return modes(plant.lin, count=6).frequencies_hz

    # ------------------------------------------------------------------ the periodic solver
    def thd(self):
        if self.option in ("theta", "modes_3d"):
            return None  # on-axis pressure / no new forcing: the paper's THD
        try:
            return thd_periodic(self.params, BIAS, VA_THD, F_THD, disc=self.option == "disc_radiation",
                                air_loading=self.option == "air_loading")
        except ConedeaError:
            return None  # the periodic solver refuses the option

    # ------------------------------------------------------------------ the time domain
    def stepper(self):
        """A function running m communication steps of the fused block, returning CPU us/step (None:
        the time domain refuses the option)."""
        if self.option in ("modes_3d",):
            return None
        p = self.params
        try:
            it = DeaIntegrator(self.model, self.eq, rtol=1e-4, h_max=1e-3, method="esdirk3",
                               air_loading=self.option == "air_loading", **({"V0": BIAS} if self.option == "R_sq" else {}))
            disc = self.option == "disc_radiation"
            speaker = FusedSpeaker(it, p.h_r, p.rho0, p.c0, disc=disc, disc_radius=p.r_i, V=BIAS,
                                   theta=math.pi / 4 if self.option == "theta" else 0.0)
        except (ConedeaError, TypeError, ValueError):
            return None
        k = [0]
        model, monitor = self.model, self.option == "E_b"

        def run(m):
            t0 = time.process_time()
            for _ in range(m):
                t = k[0] * H
                V = BIAS + VA_THD * math.sin(2 * math.pi * F_STEP * (t + H))
                speaker.step(t, H, V)
                if monitor:  # what the FMUs' breakdown monitor adds with E_b set: the step's end field
                    float(max(model.element_fields(speaker.positions, V)))
                k[0] += 1
            return (time.process_time() - t0) / m * 1e6

        run(300)  # warm-up
        return run


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def measure(n: int, repeats: int, steps: int) -> dict:
    cases = {o: Case(n, o) for o in OPTIONS}
    runs = {o: cases[o].stepper() for o in OPTIONS}
    spl_t, thd_t, step_t = ({o: [] for o in OPTIONS} for _ in range(3))
    curves, thds = {}, {}
    for o in OPTIONS:  # warm-up: first calls (caches, lazy imports) are not timed
        cases[o].spl_curve(), cases[o].thd()
    for r in range(repeats):
        for o in OPTIONS:  # alternate: every option in every repeat
            t, curves[o] = timed(cases[o].spl_curve)
            spl_t[o].append(t)
            if r < max(1, repeats // 2):
                t, thds[o] = timed(cases[o].thd)
                thd_t[o].append(t)
            if runs[o] is not None:
                step_t[o].append(runs[o](steps))
    base_modes = cases["paper"].mode_frequencies()
    rows = {}
    for o in OPTIONS:
        row = {"spl_s": statistics.median(spl_t[o]), "thd_s": statistics.median(thd_t[o]) if thds[o] else None,
               "step_us": statistics.median(step_t[o]) if step_t[o] else None}
        row["dspl_db"] = None if curves[o] is None else float(np.max(np.abs(curves[o] - curves["paper"])))
        row["modes"] = None if o in ("modes_3d",) else (cases[o].mode_frequencies() / base_modes - 1.0)
        row["thd"] = None if thds[o] is None else thds[o].thd
        if o == "E_b" and thds[o] is not None:
            row["peak_field"] = thds[o].settings.get("peak_field_V_per_m")
        if o == "modes_3d":
            row["modes3d"] = [(m.frequencies_hz[:2], m.kinds[:2]) for m in cases[o].modes3d]
        if o == "theta":  # the directivity index at 1 and 3 kHz (the membrane alone)
            row["di_db"] = directivity(cases[o].plant, [1000.0, 3000.0], [0.0], VA_SPL,
                                       index_points=0).directivity_index_db.tolist()
        rows[o] = row
    return rows


def _ratio(x, base):
    return "-" if x is None else f"{x / base:.2f}"


def table(results: dict) -> str:
    lines = ["| n | option | 1000-point SPL curve [s] | ratio | THD point [s] | ratio | time-domain step [us] | ratio | "
             "what moves |", "|---|---|---|---|---|---|---|---|---|"]
    for n, rows in results.items():
        base = rows["paper"]
        for o in OPTIONS:
            r = rows[o]
            moves = []
            if r["dspl_db"] is not None and o != "paper":
                moves.append(f"SPL up to {r['dspl_db']:.2f} dB" + (" below the axis's" if o == "theta" else ""))
            if r["modes"] is not None and o != "paper":
                change = np.abs(r["modes"])
                moves.append("modes 1-6 unchanged" + (" (the line is electrical)" if o == "R_sq" else "")
                             if np.max(change) < 1e-12 else
                             "modes 1-6 " + ", ".join(f"{100 * x:+.1f}" for x in r["modes"]) + " %")
            if o == "modes_3d":
                moves.append(f"not in the SPL curve or a THD point (nothing radiates on the axis); their eigensolve for "
                             f"m = 1 and 2 takes {r['spl_s']:.3f} s; new modes, lowest " + "; ".join(
                    f"m = {m}: " + ", ".join(f"{f:.0f} Hz {k}" for f, k in zip(fr, kd))
                    for m, (fr, kd) in zip((1, 2), r["modes3d"])) + "; the axisymmetric ones unchanged")
            if o == "theta":
                moves.append(f"directivity index {r['di_db'][0]:.1f} / {r['di_db'][1]:.1f} dB at 1 / 3 kHz")
            if r["thd"] is not None:
                moves.append(f"THD {100 * r['thd']:.2f} %")
            if o == "E_b" and r.get("peak_field"):
                moves.append(f"peak field {r['peak_field'] / 1e6:.1f} kV/mm")
            thd_cell = "-" if r["thd_s"] is None else f"{r['thd_s']:.3f}"
            step_cell = "-" if r["step_us"] is None else f"{r['step_us']:.1f}"
            spl_cell, spl_ratio = ("-", "-") if o == "modes_3d" else (f"{r['spl_s']:.3f}", _ratio(r["spl_s"], base["spl_s"]))
            lines.append(
                f"| {n} | {LABEL[o]} | {spl_cell} | {spl_ratio} | {thd_cell} | "
                f"{_ratio(r['thd_s'], base['thd_s'])} | {step_cell} | {_ratio(r['step_us'], base['step_us'])} | "
                f"{'; '.join(moves) or '-'} |")
    return "\n".join(lines)


def write(text: str) -> Path:
    path = ROOT / "docs" / "accuracy.md"
    doc = path.read_text()
    if BEGIN not in doc or END not in doc:
        raise SystemExit(f"{path} has no markers {BEGIN!r} ... {END!r}")
    head, rest = doc.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000, help="communication steps per time-domain run")
    ap.add_argument("--write", action="store_true", help="put the table into docs/accuracy.md")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    thd_periodic(default_parameters(), BIAS, VA_THD, F_THD, harmonics_count=4)  # compile before timing
    results = {n: measure(n, args.repeats, args.steps) for n in (5, 40)}
    text = table(results)
    print(text)
    if args.write:
        print(f"wrote {write(text)}")


if __name__ == "__main__":
    main()

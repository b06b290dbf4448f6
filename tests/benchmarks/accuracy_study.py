"""The speed-accuracy trade of every knob, measured: regenerates docs/accuracy.md, its Pareto plots
and the table the `--accuracy` option reads (system/conedea/data/accuracy.json).

Run:  python tests/benchmarks/accuracy_study.py [--repeats 3] [--quick]

Knobs: the number of elements (1 ... 200; n = 1 is the single-degree-of-freedom pumping model of a
truncated cone), the integrator and its tolerance, the communication step (1/192 kHz ... 1/8 kHz),
the radiator level (none, a common far-field delay, per-element retarded times), and linear against
nonlinear dynamics. Quantities: the disc position at 0 and 2.5 kV, the first 8 eigenfrequencies at
1.5 kV, the SPL curve (largest dB error over 100-3000 Hz, V0 = 1.5 kV, Va = 200 V), the THD at 400
and 2000 Hz (sine drive, V0 = 1.5 kV, Va = 600 V). Each error is against a converged reference (its
own convergence is checked and printed); each cost is the median wall time of several runs.
"""

from __future__ import annotations

import argparse
import datetime
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "system"), str(ROOT / "fmu_src")]

from conedea.analysis.distortion_cosim import thd_cosim  # noqa: E402
from conedea.analysis.linear import LinearPlant  # noqa: E402
from conedea.report.plots import plt, save  # noqa: E402
from conedea.analysis.distortion import thd_periodic  # noqa: E402
from conedea_plant import ConeDEA, ConedeaError, default_parameters  # noqa: E402
from conedea_plant.linear import linearize, modes  # noqa: E402
from conedea_plant.radiator import pressure_kernel, spl  # noqa: E402
from conedea_plant.statics import equilibrium  # noqa: E402

BASE = default_parameters()
SPL_F = np.geomspace(100.0, 3000.0, 200)


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def statics(n):
    model = ConeDEA(BASE.replace(n=n))
    eq0 = equilibrium(model, 0.0)
    return np.array([eq0.z_disc, equilibrium(model, 2500.0, start=eq0).z_disc])


def eigen8(n):
    f = modes(linearize(ConeDEA(BASE.replace(n=n)), 1500.0), count=8).frequencies_hz
    return f


def spl_curve(n, level="retarded"):
    model = ConeDEA(BASE.replace(n=n))
    plant = LinearPlant.at_bias(model, 1500.0)
    w = 2 * np.pi * SPL_F
    dq = plant.node_response(w)[:, :, 0]
    P = pressure_kernel(model, plant.q0, w, level=level)
    return spl(np.abs(np.einsum("fi,fi->f", P, dq)) * 200.0)


def study(repeats: int, quick: bool) -> dict:
    table: dict[str, list[dict]] = {}
    log = []

    def say(text):
        print(text, flush=True)
        log.append(text)

    # ------------------------------------------------------------ elements: statics, modes, SPL
    ns = [1, 2, 3, 5, 8, 10, 20, 40, 80, 200]
    ref_z, ref_z2 = statics(400), statics(200)
    say(f"reference z_disc (n = 400) {ref_z * 1e3} mm; n = 200 differs by {np.max(np.abs(ref_z2 / ref_z - 1)):.1e}")
    ref_f, ref_f2 = eigen8(400), eigen8(200)
    say(f"reference f1..f8 (n = 400) {np.round(ref_f, 2)} Hz; n = 200 differs by {np.max(np.abs(ref_f2 / ref_f - 1)):.1e}")
    ref_spl, ref_spl2 = spl_curve(400), spl_curve(200)
    say(f"reference SPL (n = 400); n = 200 differs by {np.max(np.abs(ref_spl2 - ref_spl)):.3f} dB")
    table["z_disc"], table["eigenfrequencies"], table["spl"] = [], [], []
    for n in ns:
        z, s = timed(lambda: statics(n), repeats)
        table["z_disc"].append({"elements": n, "error": float(np.max(np.abs(z / ref_z - 1))), "seconds": s})
        if 2 * n - 1 >= 8:
            f, s = timed(lambda: eigen8(n), repeats)
            table["eigenfrequencies"].append({"elements": n, "error": float(np.max(np.abs(f / ref_f - 1))), "seconds": s})
        c, s = timed(lambda: spl_curve(n), repeats)
        table["spl"].append({"elements": n, "error_db": float(np.max(np.abs(c - ref_spl))),
                             "mean_error_db": float(np.mean(np.abs(c - ref_spl))), "seconds": s})
        say(f"n = {n:3d}: z {table['z_disc'][-1]['error']:.2e}, "
            f"f {table['eigenfrequencies'][-1]['error'] if 2 * n - 1 >= 8 else float('nan'):.2e}, "
            f"SPL {table['spl'][-1]['error_db']:.3f} dB")

    # ------------------------------------------------------------ elements: THD (periodic solver)
    # THD at 2 kHz depends on the modes near its harmonics (4-6 kHz), which few elements place
    # poorly: the reference needs n = 40 (checked against n = 30)
    thd_ns = [1, 2, 3, 5, 8, 10, 15] if quick else [1, 2, 3, 5, 8, 10, 15, 20, 30]
    ref_n, check_n = (30, 20) if quick else (40, 30)
    ref = {f: thd_periodic(BASE.replace(n=ref_n), 1500, 600, f, "sine", 12).thd for f in (400.0, 2000.0)}
    check = {f: thd_periodic(BASE.replace(n=check_n), 1500, 600, f, "sine", 12).thd for f in (400.0, 2000.0)}
    say(f"reference THD (n = {ref_n}, 12 harmonics) {ref}; n = {check_n} differs by "
        f"{max(abs(check[f] / ref[f] - 1) for f in ref):.1e}")
    table["thd"] = []
    for n in thd_ns:
        for H in (8, 12):
            def point():
                return {f: thd_periodic(BASE.replace(n=n), 1500, 600, f, "sine", H).thd for f in (400.0, 2000.0)}
            got, s = timed(point, repeats)
            err = max(abs(got[f] / ref[f] - 1) for f in ref)
            table["thd"].append({"elements": n, "harmonics": H, "error": float(err), "seconds": s / 2})
        say(f"n = {n:3d}: THD error {table['thd'][-1]['error']:.2e} (H = 12)")

    # ------------------------------------------------------------ time domain: integrator, step
    p5 = BASE
    ref5 = {f: thd_periodic(p5, 1500, 600, f, "sine", 24).thd for f in (400.0,)}
    table["thd_cosim"] = []
    rates = [8000.0, 16000.0, 48000.0, 96000.0] + ([] if quick else [192000.0])
    for rate in rates:
        for method in ("trbdf2", "esdirk3"):
            for rtol in ((1e-4, 1e-6) if quick else (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)):
                t = time.perf_counter()
                try:
                    got = thd_cosim(p5, 1500, 600, 400.0, "sine", rtol=rtol, sample_rate=rate, method=method,
                                    tol=1e-6)  # the pumping transient decays 15 % a period: stop late
                except ConedeaError as exc:
                    say(f"co-simulation {rate / 1e3:5.0f} kHz: {exc}")
                    break
                s = time.perf_counter() - t
                table["thd_cosim"].append({"elements": 5, "sample_rate": rate, "method": method, "rtol": rtol,
                                           "error": float(abs(got.thd / ref5[400.0] - 1)), "seconds": s,
                                           "periods": got.settings["periods"]})
                say(f"co-simulation {rate / 1e3:5.0f} kHz {method:8s} rtol {rtol:.0e}: THD error "
                    f"{table['thd_cosim'][-1]['error']:.2e} in {s:.2f} s")

    # ------------------------------------------------------------ radiator level and linearity
    table["radiator"] = []
    for level in ("retarded", "far-field"):
        c, s = timed(lambda: spl_curve(5, level), repeats)
        table["radiator"].append({"level": level, "error_db": float(np.max(np.abs(c - spl_curve(5)))), "seconds": s})
    model = ConeDEA(p5)
    _, s_none = timed(lambda: LinearPlant.at_bias(model, 1500.0).node_response(2 * np.pi * SPL_F), repeats)
    table["radiator"].append({"level": "none", "error_db": None, "seconds": s_none})
    table["linearity"] = []
    for f in (400.0, 2000.0):
        lin_spl, s_lin = timed(lambda: float(LinearPlant.at_bias(model, 1500.0).spl_curve(np.array([f]), 600.0).spl_db[0]),
                               repeats)
        nl, s_nl = timed(lambda: thd_periodic(p5, 1500, 600, f, "sine", 16), repeats)
        table["linearity"].append({"frequency_hz": f, "spl_error_db_linear": float(lin_spl - nl.spl_db),
                                   "thd_nonlinear": nl.thd, "seconds_linear": s_lin, "seconds_nonlinear": s_nl})
        say(f"{f:g} Hz: linear SPL off by {lin_spl - nl.spl_db:+.2f} dB, misses a THD of {100 * nl.thd:.1f} %")
    return {"generated": datetime.date.today().isoformat(), "repeats": repeats, "quick": quick,
            "references": {"z_disc_m": ref_z.tolist(), "eigenfrequencies_hz": ref_f.tolist(),
                           "thd_elements": ref_n, "thd": {str(k): v for k, v in ref.items()}},
            "quantities": table, "log": log}


def pareto(path, rows, error_key, label_key, title, ylabel):
    fig, ax = plt.subplots(figsize=(6, 4))
    xs = [r["seconds"] for r in rows]
    ys = [max(r[error_key], 1e-16) for r in rows]
    ax.loglog(xs, ys, "o-")
    for r, x, y in zip(rows, xs, ys):
        ax.annotate(str(r[label_key]), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel("wall time [s] (median)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    save(fig, path)


def write_docs(result: dict, docs: Path) -> None:
    q = result["quantities"]
    pareto(docs / "accuracy_z_disc.png", q["z_disc"], "error", "elements", "disc position (0 and 2.5 kV)", "relative error")
    pareto(docs / "accuracy_eigenfrequencies.png", q["eigenfrequencies"], "error", "elements",
           "first 8 eigenfrequencies (1.5 kV)", "largest relative error")
    pareto(docs / "accuracy_spl.png", q["spl"], "error_db", "elements", "SPL curve 100-3000 Hz", "largest error [dB]")
    thd16 = [r for r in q["thd"] if r["harmonics"] == 12]
    pareto(docs / "accuracy_thd.png", thd16, "error", "elements", "THD at 400 and 2000 Hz (periodic solver)",
           "largest relative error")
    cosim48 = [dict(r, label=f"{r['method']} {r['rtol']:.0e}") for r in q["thd_cosim"] if r["sample_rate"] == 48000.0]
    pareto(docs / "accuracy_thd_cosim.png", cosim48, "error", "label", "THD at 400 Hz by co-simulation, 48 kHz",
           "relative error")
    lines = ["# The speed-accuracy trade, measured", "",
             f"Generated {result['generated']} by `python tests/benchmarks/accuracy_study.py` (medians of "
             f"{result['repeats']} runs on this machine; {'quick run' if result['quick'] else 'full run'}). "
             "Errors are against converged references; the `--accuracy` option of `modes`, `spl`, `thd`, "
             "`static` and of scenes reads the same table (`system/conedea/data/accuracy.json`).", "",
             "References and their own convergence:", ""] + [f"- {line}" for line in result["log"] if line.startswith("reference")] + [""]

    def table(rows, columns):
        out = ["| " + " | ".join(c for c, _ in columns) + " |", "|" + "---|" * len(columns)]
        for r in rows:
            out.append("| " + " | ".join(fmt(r) for _, fmt in columns) + " |")
        return out + [""]

    e = lambda key: (lambda r: "n/a" if r.get(key) is None else f"{r[key]:.2e}")
    ms = lambda r: f"{1e3 * r['seconds']:.2f}"
    lines += ["## Number of elements", "", "n = 1 is the single-degree-of-freedom pumping model of a truncated cone "
              "(the model of earlier cone-DEA work): one coordinate, the disc.", "",
              "### Disc position at 0 and 2.5 kV", "", "![](accuracy_z_disc.png)", ""]
    lines += table(q["z_disc"], [("n", lambda r: str(r["elements"])), ("relative error", e("error")), ("ms", ms)])
    lines += ["### First 8 eigenfrequencies at 1.5 kV (n >= 5: fewer elements have fewer than 8 modes)", "",
              "![](accuracy_eigenfrequencies.png)", ""]
    lines += table(q["eigenfrequencies"], [("n", lambda r: str(r["elements"])), ("largest relative error", e("error")), ("ms", ms)])
    lines += ["### SPL curve, largest error over 100-3000 Hz", "", "![](accuracy_spl.png)", ""]
    lines += ["The largest error sits at the anti-resonance dips, which move with the modes; the mean error "
              "says more about the curve as a whole.", ""]
    lines += table(q["spl"], [("n", lambda r: str(r["elements"])), ("largest [dB]", lambda r: f"{r['error_db']:.3f}"),
                              ("mean [dB]", lambda r: f"{r['mean_error_db']:.3f}"), ("ms", ms)])
    lines += ["### THD at 400 and 2000 Hz (periodic solver, H harmonics)", "", "![](accuracy_thd.png)", ""]
    lines += table(q["thd"], [("n", lambda r: str(r["elements"])), ("H", lambda r: str(r["harmonics"])),
                              ("largest relative error", e("error")), ("ms per point", ms)])
    lines += ["## Integrator, tolerance and communication step (co-simulation, n = 5, THD at 400 Hz)", "",
              "Error against the periodic solver on the same n = 5 model: what the time integration and the "
              "held input cost. The run stops at a detected steady state, so the time includes the transient.", "",
              "![](accuracy_thd_cosim.png)", ""]
    lines += table(q["thd_cosim"], [("rate", lambda r: f"{r['sample_rate'] / 1e3:g} kHz"), ("method", lambda r: r["method"]),
                                    ("rtol", lambda r: f"{r['rtol']:.0e}"), ("relative error", e("error")),
                                    ("s", lambda r: f"{r['seconds']:.2f}")])
    lines += ["## Radiator level (SPL curve, n = 5)", ""]
    lines += table(q["radiator"], [("level", lambda r: r["level"]),
                                   ("largest error [dB]", lambda r: "no pressure" if r["error_db"] is None else f"{r['error_db']:.3f}"),
                                   ("ms", ms)])
    lines += ["## Linear against nonlinear dynamics (sine, V0 = 1.5 kV, Va = 600 V, n = 5)", ""]
    lines += table(q["linearity"], [("f", lambda r: f"{r['frequency_hz']:g} Hz"),
                                    ("linear SPL error [dB]", lambda r: f"{r['spl_error_db_linear']:+.2f}"),
                                    ("THD the linear model misses", lambda r: f"{100 * r['thd_nonlinear']:.1f} %"),
                                    ("ms linear / nonlinear", lambda r: f"{1e3 * r['seconds_linear']:.1f} / {1e3 * r['seconds_nonlinear']:.1f}")])
    lines += ["## Recommended settings", ""]
    for target in (1e-1, 1e-2, 1e-3):
        picks = []
        for name, key in (("z_disc", "error"), ("eigenfrequencies", "error"), ("thd", "error")):
            ok = [r for r in q[name] if r[key] is not None and r[key] <= target]
            picks.append(f"{name}: " + (f"n = {min(ok, key=lambda r: r['seconds'])['elements']}" if ok else "not reached"))
        db = 20 * np.log10(1 + target)
        ok = [r for r in q["spl"] if r["error_db"] <= db]
        picks.append(f"spl ({db:.2f} dB): " + (f"n = {min(ok, key=lambda r: r['seconds'])['elements']}" if ok else "not reached"))
        okc = [r for r in q["thd_cosim"] if r["error"] <= target]
        if okc:
            c = min(okc, key=lambda r: r["seconds"])
            picks.append(f"THD by co-simulation: {c['sample_rate'] / 1e3:g} kHz, {c['method']}, rtol {c['rtol']:.0e}")
        lines.append(f"- **{target:g} relative**: " + "; ".join(picks))
    lines += ["", "Time-domain results at a 48 kHz communication step carry an error of order w h/2 in phase (the "
              "held input, see tests/test_cosim.py); for distortion the periodic solver is both faster and more "
              "accurate, and the co-simulation is for signals (audio, transients).", "",
              "## Fidelity options beyond the paper", "",
              "What air loading and the directivity cost and how far they move the results: "
              "[options.md](options.md) (tests/benchmarks/bench_options.py).", ""]
    (docs / "accuracy.md").write_text("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    result = study(args.repeats, args.quick)
    data = ROOT / "system" / "conedea" / "data"
    data.mkdir(exist_ok=True)
    (data / "accuracy.json").write_text(json.dumps({k: v for k, v in result.items() if k != "log"}, indent=1))
    write_docs(result, ROOT / "docs")
    print(f"wrote {ROOT / 'docs' / 'accuracy.md'} and {data / 'accuracy.json'}")


if __name__ == "__main__":
    main()

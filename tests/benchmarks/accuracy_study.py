"""The speed-accuracy trade of every knob, measured: regenerates docs/accuracy.md, its Pareto plots
and the table the `--accuracy` option reads (system/conedea/data/accuracy.json).

Run:  python tests/benchmarks/accuracy_study.py [--repeats 5] [--quick]

Knobs: the number of elements (1 ... 200; n = 1 is the single-degree-of-freedom pumping model of a
truncated cone), the integrator and its tolerance, the communication step (1/192 kHz ... 1/8 kHz),
the radiator level (none, a common far-field delay, per-element retarded times), and linear against
nonlinear dynamics. Quantities: the disc position at 0 and 2.5 kV, the first 8 eigenfrequencies at
1.5 kV, the SPL curve (largest dB error over 100-3000 Hz, V0 = 1.5 kV, Va = 200 V), the THD at 400
and 2000 Hz (sine drive, V0 = 1.5 kV, Va = 600 V). Each error is against a reference that is itself
converged: the finest of a refinement whose last doubling of n changes the quantity by less than
0.1 % (0.01 dB for the SPL curve), the change shown beside it. An error is quoted only where that
change is less than a tenth of it (the project's rule for a converged reference); a smaller error is
written ``< 10 x change``, below what the reference resolves, and drawn hollow. Each cost is the minimum and the median
wall time of several runs with single-threaded BLAS (set here before numpy loads). For the THD at
2 kHz the study also measures what reaches 1 % cheapest: plain refinement, Richardson extrapolation
of a pair (n, 2n), and the adaptive refinement of ``--accuracy``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "system"), str(ROOT / "fmu_src")]

from conedea.analysis.accuracy import floors  # noqa: E402
from conedea.analysis.distortion_cosim import thd_cosim  # noqa: E402
from conedea.analysis.linear import LinearPlant  # noqa: E402
from conedea.report.plots import plt, save  # noqa: E402
from conedea.analysis.convergence import refine  # noqa: E402
from conedea.analysis.distortion import thd_periodic  # noqa: E402
from conedea_plant import ConeDEA, ConedeaError, default_parameters  # noqa: E402
from conedea_plant.linear import linearize, modes  # noqa: E402
from conedea_plant.radiator import pressure_kernel, spl  # noqa: E402
from conedea_plant.statics import equilibrium  # noqa: E402

BASE = default_parameters()
SPL_F = np.geomspace(100.0, 3000.0, 200)


def timed(fn, repeats):
    """``(result, minimum, median)`` wall time [s] of ``repeats`` calls."""
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, min(times), statistics.median(times)


def reps_for(seconds: float, repeats: int) -> int:
    """Fewer repeats for the expensive points (each still at least 3)."""
    return repeats if seconds < 0.5 else max(3, repeats // 2)


def statics(n):
    model = ConeDEA(BASE.replace(n=n))
    eq0 = equilibrium(model, 0.0)
    return np.array([eq0.z_disc, equilibrium(model, 2500.0, start=eq0).z_disc])


def eigen8(n):
    return modes(linearize(ConeDEA(BASE.replace(n=n)), 1500.0), count=8).frequencies_hz


def thd_at(n, f, H=16):
    return thd_periodic(BASE.replace(n=n), 1500, 600, f, "sine", H).thd


def reference(fun, fine, finer, db=False):
    """The finest value and the change of the last doubling (relative, or dB)."""
    a, b = np.atleast_1d(fun(fine)), np.atleast_1d(fun(finer))
    change = float(np.max(np.abs(b - a))) if db else float(np.max(np.abs(b / a - 1)))
    return b, change


def spl_curve(n, level="retarded"):
    model = ConeDEA(BASE.replace(n=n))
    plant = LinearPlant.at_bias(model, 1500.0)
    w = 2 * np.pi * SPL_F
    dq = plant.node_response(w)[:, :, 0]
    P = pressure_kernel(model, plant.q0, w, level=level)
    return spl(np.abs(np.einsum("fi,fi->f", P, dq)) * 200.0)


def cosim_study(quick: bool, say) -> tuple[dict, list[dict]]:
    """The co-simulation's THD at 400 Hz (n = 5) against the periodic solver's, over the communication
    rate, the integrator and its tolerance: (the reference's entry, the rows)."""
    p5 = BASE
    ref5, ch = reference(lambda H: thd_periodic(p5, 1500, 600, 400.0, "sine", H).thd, 16, 24)
    say(f"reference THD at 400 Hz of the n = 5 model (periodic, 24 harmonics) {ref5[0]:.6f}; from 16 harmonics it changes by {ch:.1e}")
    rows = []
    rates = [8000.0, 16000.0, 48000.0, 96000.0] + ([] if quick else [192000.0])
    for rate in rates:
        for method in ("trbdf2", "esdirk3"):
            for rtol in ((1e-4, 1e-6) if quick else (1e-3, 1e-5, 1e-7)):
                try:
                    got, lo, med = timed(lambda: thd_cosim(p5, 1500, 600, 400.0, "sine", rtol=rtol, sample_rate=rate,
                                                           method=method, tol=1e-6), 1 if quick else 2)
                except ConedeaError as exc:
                    say(f"co-simulation {rate / 1e3:5.0f} kHz {method}: {exc}")
                    break
                rows.append({"elements": 5, "sample_rate": rate, "method": method, "rtol": rtol,
                             "error": float(abs(got.thd / ref5[0] - 1)), "seconds": med,
                             "seconds_min": lo, "periods": got.settings["periods"]})
                say(f"co-simulation {rate / 1e3:5.0f} kHz {method:8s} rtol {rtol:.0e}: THD error "
                    f"{rows[-1]['error']:.2e} in {med:.2f} s")
    return {"elements": 5, "harmonics": 24, "change": ch, "value": float(ref5[0])}, rows


def study(repeats: int, quick: bool) -> dict:
    table: dict[str, list[dict]] = {}
    log, refs = [], {}

    def say(text):
        print(text, flush=True)
        log.append(text)

    def row(fun, n, error_of, **extra):
        out, lo, med = timed(lambda: fun(n), 1)
        out, lo2, med2 = timed(lambda: fun(n), reps_for(lo, repeats))
        return {"elements": n, **error_of(out), "seconds": med2, "seconds_min": min(lo, lo2), **extra}

    # ------------------------------------------------------------ references, themselves converged
    ref_z, ch = reference(statics, *((400, 800) if quick else (800, 1600)))
    refs["z_disc"] = {"elements": 800 if quick else 1600, "change": ch}
    say(f"reference z_disc (n = {refs['z_disc']['elements']}) {ref_z * 1e3} mm; the last doubling changes it by {ch:.1e}")
    ref_f, ch = reference(eigen8, *((1250, 2500) if quick else (2500, 5000)))
    refs["eigenfrequencies"] = {"elements": 2500 if quick else 5000, "change": ch}
    say(f"reference f1..f8 (n = {refs['eigenfrequencies']['elements']}) {np.round(ref_f, 2)} Hz; the last doubling changes them by {ch:.1e}")
    ref_spl, ch = reference(spl_curve, *((400, 800) if quick else (1600, 3200)), db=True)
    refs["spl"] = {"elements": 800 if quick else 3200, "change_db": ch}
    say(f"reference SPL (n = {refs['spl']['elements']}); the last doubling changes it by {ch:.4f} dB")
    ref_thd = {}
    for f in (400.0, 2000.0):
        fine = (320, 640) if quick else (640, 1280)
        v, ch = reference(lambda n: thd_at(n, f), *fine)
        ref_thd[f] = float(v[0])
        refs[f"thd_{f:g}"] = {"elements": fine[1], "change": ch, "value": ref_thd[f]}
        say(f"reference THD at {f:g} Hz (n = {fine[1]}, 16 harmonics) {ref_thd[f]:.6f}; the last doubling changes it by {ch:.1e}")

    # ------------------------------------------------------------ elements: statics, modes, SPL
    ns = [1, 2, 3, 5, 10, 20, 40, 80, 160] + ([] if quick else [320])
    table["z_disc"] = [row(statics, n, lambda z: {"error": float(np.max(np.abs(z / ref_z - 1)))}) for n in ns]
    table["eigenfrequencies"] = [row(eigen8, n, lambda f: {"error": float(np.max(np.abs(f / ref_f - 1)))})
                                 for n in ns + ([640, 1280] if not quick else []) if 2 * n - 1 >= 8]
    table["spl"] = [row(spl_curve, n, lambda c: {"error_db": float(np.max(np.abs(c - ref_spl))),
                                                  "mean_error_db": float(np.mean(np.abs(c - ref_spl)))}) for n in ns]
    for name in ("z_disc", "eigenfrequencies", "spl"):
        say(f"{name}: " + ", ".join(f"n = {r['elements']}: {r.get('error', r.get('error_db')):.2e}" for r in table[name]))

    # ------------------------------------------------------------ elements: THD (periodic solver)
    thd_ns = [1, 2, 3, 5, 10, 20, 40, 80, 160] + ([] if quick else [320])
    for f in (400.0, 2000.0):
        key = "thd_400" if f == 400.0 else "thd_2000"
        table[key] = []
        for n in thd_ns:
            for H in ((12, 16) if n <= 20 else (16,)):
                table[key].append(row(lambda k: thd_at(k, f, H), n,
                                      lambda v: {"error": float(abs(v / ref_thd[f] - 1)), "value": float(v)}, harmonics=H))
        say(f"THD at {f:g} Hz: " + ", ".join(f"n = {r['elements']}: {r['error']:.2e}" for r in table[key] if r["harmonics"] == 16))
    # the old key the --accuracy table of scenes reads: the larger error of the two frequencies
    table["thd"] = [dict(a, error=max(a["error"], b["error"]), seconds=(a["seconds"] + b["seconds"]) / 2,
                         seconds_min=(a["seconds_min"] + b["seconds_min"]) / 2)
                    for a, b in zip(table["thd_400"], table["thd_2000"])]  # the same (n, H) rows in order

    # ------------------------------------------------------------ THD at 2 kHz to 1 %: three ways
    plain = {r["elements"]: r for r in table["thd_2000"] if r["harmonics"] == 16}
    table["thd_2000_methods"] = []
    for r in plain.values():
        table["thd_2000_methods"].append({"method": "plain", "label": f"n = {r['elements']}", "error": r["error"],
                                          "seconds": r["seconds"], "seconds_min": r["seconds_min"]})
    for n in thd_ns:
        if 2 * n in plain and n >= 5:
            a, b = plain[n], plain[2 * n]
            extrapolated = b["value"] + (b["value"] - a["value"]) / 3.0
            table["thd_2000_methods"].append({"method": "Richardson (n, 2n)", "label": f"n = {n}, {2 * n}",
                                              "error": float(abs(extrapolated / ref_thd[2000.0] - 1)),
                                              "seconds": a["seconds"] + b["seconds"],
                                              "seconds_min": a["seconds_min"] + b["seconds_min"]})
    for target in (1e-1, 1e-2, 1e-3):
        def adaptive():
            return refine(lambda n: thd_at(n, 2000.0), target, 10, 1280)
        res, lo, med = timed(adaptive, 2)
        table["thd_2000_methods"].append({"method": "--accuracy", "label": f"{target:g} (n <= {res.elements})",
                                          "error": float(abs(res.value[0] / ref_thd[2000.0] - 1)),
                                          "estimate": res.error_estimate, "seconds": med, "seconds_min": lo})
    for m in table["thd_2000_methods"]:
        say(f"THD 2 kHz {m['method']:>18} {m['label']:>16}: error {m['error']:.2e} in {m['seconds']:.3f} s")

    # ------------------------------------------------------------ time domain: integrator, step
    p5 = BASE
    refs["thd_cosim"], table["thd_cosim"] = cosim_study(quick, say)

    # ------------------------------------------------------------ radiator level and linearity
    table["radiator"] = []
    for level in ("retarded", "far-field"):
        c, lo, med = timed(lambda: spl_curve(5, level), repeats)
        table["radiator"].append({"level": level, "error_db": float(np.max(np.abs(c - spl_curve(5)))), "seconds": med,
                                  "seconds_min": lo})
    model = ConeDEA(p5)
    _, lo, med = timed(lambda: LinearPlant.at_bias(model, 1500.0).node_response(2 * np.pi * SPL_F), repeats)
    table["radiator"].append({"level": "none", "error_db": None, "seconds": med, "seconds_min": lo})
    table["linearity"] = []
    for f in (400.0, 2000.0):
        lin_spl, _, s_lin = timed(lambda: float(LinearPlant.at_bias(model, 1500.0).spl_curve(np.array([f]), 600.0).spl_db[0]),
                                  repeats)
        nl, _, s_nl = timed(lambda: thd_periodic(p5, 1500, 600, f, "sine", 16), repeats)
        table["linearity"].append({"frequency_hz": f, "spl_error_db_linear": float(lin_spl - nl.spl_db),
                                   "thd_nonlinear": nl.thd, "seconds_linear": s_lin, "seconds_nonlinear": s_nl})
        say(f"{f:g} Hz: linear SPL off by {lin_spl - nl.spl_db:+.2f} dB, misses a THD of {100 * nl.thd:.1f} %")
    return {"generated": datetime.date.today().isoformat(), "repeats": repeats, "quick": quick,
            "references": {"z_disc_m": ref_z.tolist(), "eigenfrequencies_hz": ref_f.tolist(),
                           "thd": {str(k): v for k, v in ref_thd.items()}, "convergence": refs},
            "quantities": table, "log": log}


def pareto(path, series, error_key, label_key, title, ylabel, target=None, floor=0.0):
    """Error against the median wall time, one line per series ``{name: rows}``; log axes. Errors below
    ``floor`` (what the reference resolves) are drawn hollow, and the floor as a dotted line."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name, rows in series.items():
        rows = [r for r in rows if r.get(error_key) is not None]
        xs = [r["seconds"] for r in rows]
        ys = [max(r[error_key], 1e-16) for r in rows]
        (line,) = ax.loglog(xs, ys, "o-", label=name)
        below = [(x, y) for x, y in zip(xs, ys) if y < floor]
        if below:
            ax.loglog(*zip(*below), "o", color=line.get_color(), markerfacecolor="white")
        for r, x, y in zip(rows, xs, ys):
            ax.annotate(str(r[label_key]), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    if target is not None:
        ax.axhline(target, color="grey", lw=0.8, ls="--")
    if floor > 0:
        ax.axhline(floor, color="black", lw=0.8, ls=":", label="resolved by the reference (hollow: below)")
    ax.set_xlabel("wall time [s] (median, single-threaded BLAS)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    if len(series) > 1 or floor > 0:
        ax.legend(fontsize=8)
    save(fig, path)


def md_table(rows, columns):
    out = ["| " + " | ".join(c for c, _ in columns) + " |", "|" + "---|" * len(columns)]
    out += ["| " + " | ".join(fmt(r) for _, fmt in columns) + " |" for r in rows]
    return out + [""]


def _e(key, floor=0.0, digits=2):
    """The error ``r[key]``, or ``< floor`` where it lies below what the reference resolves."""
    def fmt(r):
        v = r.get(key)
        if v is None:
            return "n/a"
        return f"< {floor:.1e}" if v < floor else f"{v:.{digits}e}"
    return fmt


def _db(key, floor, digits):
    return lambda r: f"< {floor:.{digits}f}" if r[key] < floor else f"{r[key]:.{digits}f}"


def _ms(r):
    return f"{1e3 * r['seconds_min']:.2f} / {1e3 * r['seconds']:.2f}"


def _cheapest(rows, key, bound):
    ok = [r for r in rows if r.get(key) is not None and r[key] <= bound]
    return min(ok, key=lambda r: r["seconds"]) if ok else None


def _reliable(rows, key, bound):
    """The fewest elements from which every finer row meets ``bound`` (a coarse n that meets it by
    chance, before the asymptotic range, does not count)."""
    rows = sorted((r for r in rows if r.get(key) is not None), key=lambda r: r["elements"])
    for i, r in enumerate(rows):
        if all(x[key] <= bound for x in rows[i:]):
            return r
    return None


def write_docs(result: dict, docs: Path) -> None:
    q, conv = result["quantities"], result["references"]["convergence"]
    fl = floors(conv)
    n_col = ("n", lambda r: str(r["elements"]))
    time_col = ("ms min / median", _ms)
    pareto(docs / "accuracy_z_disc.png", {"elements": q["z_disc"]}, "error", "elements", "disc position (0 and 2.5 kV)",
           "relative error", floor=fl["z_disc"])
    pareto(docs / "accuracy_eigenfrequencies.png", {"elements": q["eigenfrequencies"]}, "error", "elements",
           "first 8 eigenfrequencies (1.5 kV)", "largest relative error", floor=fl["eigenfrequencies"])
    pareto(docs / "accuracy_spl.png", {"elements": q["spl"]}, "error_db", "elements", "SPL curve 100-3000 Hz",
           "largest error [dB]", floor=fl["spl"])
    for f in ("400", "2000"):
        rows = [r for r in q[f"thd_{f}"] if r["harmonics"] == 16]
        series = {"plain refinement": rows}
        if f == "2000":
            series = {m: [r for r in q["thd_2000_methods"] if r["method"] == m]
                      for m in ("plain", "Richardson (n, 2n)", "--accuracy")}
        pareto(docs / f"accuracy_thd_{f}.png", series, "error", "label" if f == "2000" else "elements",
               f"THD at {f} Hz (periodic solver, 16 harmonics)", "relative error", target=1e-2, floor=fl[f"thd_{f}"])
    cosim = {f"{m} {r / 1e3:g} kHz": [dict(x, label=f"{x['rtol']:.0e}") for x in q["thd_cosim"]
                                      if x["method"] == m and x["sample_rate"] == r]
             for m in ("trbdf2", "esdirk3") for r in sorted({x["sample_rate"] for x in q["thd_cosim"]})}
    pareto(docs / "accuracy_thd_cosim.png", {k: v for k, v in cosim.items() if v}, "error", "label",
           "THD at 400 Hz by co-simulation (n = 5)", "relative error", floor=fl["thd_cosim"])
    lines = ["# The speed-accuracy trade, measured", "",
             f"Generated {result['generated']} by `python tests/benchmarks/accuracy_study.py` ({result['repeats']} "
             f"repeats of each point, fewer (at least 3) for points over 0.5 s; {'quick run' if result['quick'] else 'full run'}); "
             "times are the minimum and the median wall time with single-threaded BLAS on a shared 2-core "
             "machine (the minimum is the steadier figure there). The scenes' `[accuracy] target` reads the "
             "same table (`system/conedea/data/accuracy.json`); the command line's `--accuracy` refines "
             "until its own error estimate meets the target (below).", "",
             "## References", "",
             "Each reference is the finest run of a refinement; the last doubling of n changed it by less "
             "than 0.1 % (0.01 dB for the SPL curve). An error is quoted only where the reference's last "
             "change is less than a tenth of it: each reference resolves errors down to ten times its last "
             "change (the last column), and a smaller error is written `< that` (below what the reference "
             "resolves; hollow in the plots).", ""]
    lines += [f"- {line}" for line in result["log"] if line.startswith("reference")] + [""]
    lines += md_table([{"name": k, **v} for k, v in conv.items()],
                      [("quantity", lambda r: r["name"]), ("reference n", lambda r: str(r["elements"])),
                       ("change of the last doubling", lambda r: f"{r['change_db']:.4f} dB" if "change_db" in r else f"{r['change']:.1e}"),
                       ("converged (< 0.1 %)", lambda r: "yes" if (r.get("change_db", 0) < 0.0087 and r.get("change", 0) < 1e-3) else "NO"),
                       ("smallest error quoted (10 x change)", lambda r: f"{fl[r['name']]:.4f} dB" if "change_db" in r else f"{fl[r['name']]:.1e}")])
    lines += ["## Number of elements", "", "n = 1 is the single-degree-of-freedom pumping model of a truncated "
              "cone: one coordinate, the disc. Every quantity converges at second order in n (observed "
              "orders in tests/test_convergence.py, tests/test_periodic_banded.py, tests/test_modes_sparse.py).", "",
              "### Disc position at 0 and 2.5 kV", "", "![](accuracy_z_disc.png)", ""]
    lines += md_table(q["z_disc"], [n_col, ("relative error", _e("error", fl["z_disc"])), time_col])
    lines += ["### First 8 eigenfrequencies at 1.5 kV", "", "![](accuracy_eigenfrequencies.png)", ""]
    lines += md_table(q["eigenfrequencies"], [n_col, ("largest relative error", _e("error", fl["eigenfrequencies"])), time_col])
    lines += ["### SPL curve, largest error over 100-3000 Hz", "", "![](accuracy_spl.png)", "",
              "The largest error sits at the anti-resonance dips, which move with the modes; the mean error "
              "says more about the curve as a whole.", ""]
    lines += md_table(q["spl"], [n_col, ("largest [dB]", _db("error_db", fl["spl"], 3)),
                                 ("mean [dB]", _db("mean_error_db", fl["spl"], 4)), time_col])
    for f in ("400", "2000"):
        lines += [f"### THD at {f} Hz (periodic solver, H harmonics)", "", f"![](accuracy_thd_{f}.png)", ""]
        lines += md_table(q[f"thd_{f}"], [n_col, ("H", lambda r: str(r["harmonics"])), ("THD", lambda r: f"{r['value']:.5f}"),
                                          ("relative error", _e("error", fl[f"thd_{f}"])), time_col])
    lines += ["### THD at 2 kHz to 1 %: plain refinement, extrapolation, adaptive refinement", "",
              "Richardson (n, 2n) is `v_2n + (v_2n - v_n)/3` (order 2); `--accuracy` doubles n from 10 until "
              "its estimate meets the target (conedea/analysis/convergence.py). The reference's last doubling "
              "changed it by " + f"{conv['thd_2000']['change']:.1e}" + ", so errors below "
              + f"{fl['thd_2000']:.1e}" + " are not resolved and are written `< " + f"{fl['thd_2000']:.1e}"
              + "`: the finest settings here are as good as the reference, and how much better is not "
              "measured. A graded mesh and a modal reduction of the membrane were "
              "not measured (not implemented).", ""]
    lines += md_table(q["thd_2000_methods"], [("method", lambda r: r["method"]), ("settings", lambda r: r["label"]),
                                              ("relative error", _e("error", fl["thd_2000"])), ("estimate", _e("estimate")), time_col])
    methods = q["thd_2000_methods"]
    plain = _reliable([dict(r, elements=int(r["label"].split()[2])) for r in methods if r["method"] == "plain"], "error", 1e-2)
    pairs = [dict(r, elements=int(r["label"].split()[2].rstrip(","))) for r in methods if r["method"] == "Richardson (n, 2n)"]
    best = {"plain refinement": plain, "Richardson (n, 2n)": _reliable(pairs, "error", 1e-2),
            "--accuracy": _cheapest([r for r in methods if r["method"] == "--accuracy"], "error", 1e-2)}
    lines += ["Cheapest to 1 %, counting a setting only where every finer one also meets it (n = 1-3 meet it "
              "by chance: the THD at 2 kHz is not monotone in n below 80): "
              + "; ".join(f"{m}: {b['label']}, error {_e('error', fl['thd_2000'], 1)(b)}, in {b['seconds']:.2f} s (median)" if b else f"{m}: not reached"
                          for m, b in best.items()) + ".", ""]
    lines += ["## Integrator, tolerance and communication step (co-simulation, n = 5, THD at 400 Hz)", "",
              "Error against the periodic solver on the same n = 5 model: what the time integration and the "
              "held input cost. The run stops at a detected steady state, so the time includes the transient."
              + (f" Measured again on {result['cosim_generated']} (`--cosim-only`: the DEA's outputs carry the "
                 "mean acceleration over each step since)." if result.get("cosim_generated") else ""), "",
              "![](accuracy_thd_cosim.png)", ""]
    lines += md_table(q["thd_cosim"], [("rate", lambda r: f"{r['sample_rate'] / 1e3:g} kHz"), ("method", lambda r: r["method"]),
                                       ("rtol", lambda r: f"{r['rtol']:.0e}"), ("relative error", _e("error", fl["thd_cosim"])),
                                       ("s min / median", lambda r: f"{r['seconds_min']:.2f} / {r['seconds']:.2f}")])
    lines += ["## Radiator level (SPL curve, n = 5)", ""]
    lines += md_table(q["radiator"], [("level", lambda r: r["level"]),
                                      ("largest error [dB]", lambda r: "no pressure" if r["error_db"] is None else f"{r['error_db']:.3f}"),
                                      time_col])
    lines += ["## Linear against nonlinear dynamics (sine, V0 = 1.5 kV, Va = 600 V, n = 5)", ""]
    lines += md_table(q["linearity"], [("f", lambda r: f"{r['frequency_hz']:g} Hz"),
                                       ("linear SPL error [dB]", lambda r: f"{r['spl_error_db_linear']:+.2f}"),
                                       ("THD the linear model misses", lambda r: f"{100 * r['thd_nonlinear']:.1f} %"),
                                       ("ms linear / nonlinear", lambda r: f"{1e3 * r['seconds_linear']:.1f} / {1e3 * r['seconds_nonlinear']:.1f}")])
    lines += ["## Fewest elements per target (plain refinement, every finer n meeting it too)", ""]
    for target in (1e-1, 1e-2, 1e-3):
        picks = []
        for name in ("z_disc", "eigenfrequencies", "thd_400", "thd_2000"):
            r = _reliable([x for x in q[name] if x.get("harmonics", 16) == 16], "error", target)
            picks.append(f"{name}: " + ("below the reference's resolution" if target < fl[name] else
                                        f"n = {r['elements']}" if r else "not reached"))
        db = 20 * np.log10(1 + target)
        r = _reliable(q["spl"], "error_db", db)
        picks.append(f"spl ({db:.2f} dB): " + ("below the reference's resolution" if db < fl["spl"] else
                                               f"n = {r['elements']}" if r else "not reached"))
        c = _cheapest(q["thd_cosim"], "error", target)
        if c:
            picks.append(f"THD by co-simulation: {c['sample_rate'] / 1e3:g} kHz, {c['method']}, rtol {c['rtol']:.0e}")
        lines.append(f"- **{target:g} relative**: " + "; ".join(picks))
    lines += ["", TIME_DOMAIN_NOTE, ""]
    # the options' cost and trade is tests/benchmarks/bench_options.py's (--write): kept as it is
    path, marker = docs / "accuracy.md", "## Fidelity options beyond the paper"
    old = path.read_text() if path.exists() else ""
    section = old[old.index(marker):] if marker in old else f"{marker}\n\n(tests/benchmarks/bench_options.py --write)\n"
    path.write_text("\n".join(lines) + "\n" + section)


#: the closing note on the time domain (docs/accuracy.md)
TIME_DOMAIN_NOTE = (
    'Time-domain results at a 48 kHz communication step carry an error of second order in the step: the '
    "voltage V(t_{k+1}) held over a step advances the motion by half a step, and the DEA's mean "
    "acceleration over the step, which the radiator stamps with the step's end, takes it back "
    '(tests/test_cosim.py: at 300 Hz amplitude 4.5e-4, phase 4e-5 rad). The DEA output the end-of-step '
    'acceleration before 2026-12-19, whose held-input sawtooth aliased onto the drive: a phase error of '
    'order w h/2 and at 100 Hz half the fundamental (tests/test_thd_reference.py, '
    'tests/benchmarks/thd_methods_scan.py). For distortion the periodic solver is both faster and more '
    'accurate, and the co-simulation is for signals (audio, transients).')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--docs-only", action="store_true", help="rebuild docs/accuracy.md and its plots from accuracy.json")
    ap.add_argument("--cosim-only", action="store_true", help="measure the co-simulation's table again (the rest from accuracy.json)")
    args = ap.parse_args()
    if args.docs_only:
        write_docs(json.loads((ROOT / "system" / "conedea" / "data" / "accuracy.json").read_text()), ROOT / "docs")
        return
    if args.cosim_only:  # the co-simulation's table again, the rest as stored
        path = ROOT / "system" / "conedea" / "data" / "accuracy.json"
        result = json.loads(path.read_text())
        result["references"]["convergence"]["thd_cosim"], result["quantities"]["thd_cosim"] = cosim_study(
            bool(result.get("quick")), print)
        result["cosim_generated"] = datetime.date.today().isoformat()
        path.write_text(json.dumps(result, indent=1))
        write_docs(result, ROOT / "docs")
        return
    result = study(args.repeats, args.quick)
    data = ROOT / "system" / "conedea" / "data"
    data.mkdir(exist_ok=True)
    (data / "accuracy.json").write_text(json.dumps(result, indent=1))
    write_docs(result, ROOT / "docs")
    print(f"wrote {ROOT / 'docs' / 'accuracy.md'} and {data / 'accuracy.json'}")


if __name__ == "__main__":
    main()

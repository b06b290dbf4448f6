"""Per-step overhead of the co-simulation master, this version beside an earlier one, in one run.

The systems are the C FMUs of tests/fmus/typed_blocks.c (TypedSource -> TypedSink), whose calls cost
well under a microsecond, so that the time per step is the master's own:
- ``real``: one Real link (y -> u), u_sum recorded: the Real-only path the speaker systems take;
  also with three Real columns, one of them an input (u), which the earlier master read through
  fmpy row by row and this one gets in the batched fmi2GetReal;
- ``typed``: every type linked (y -> u, count -> n, odd -> b, label -> s, phase -> e, phase -> m),
  six columns of four types recorded (this version only: the earlier master refuses it).
Optionally (``--speaker``) the design's chain driver -> DEA -> radiator FMUs at n = 5 and 48 kHz,
whose recorded pressure and disc position must be bit-identical in both versions (printed).

Run:  PYTHONPATH=fmu_src:system:tests python tests/benchmarks/bench_master.py [--baseline REV] [--steps N]
                [--c-vs-python] [--speaker] [--timing]
The baseline is ``system/conedea/cosim/master.py`` at git revision REV (default b26d2bf, the
Real-only master before issue 12 item 8), loaded from git into a temporary module. With
``--c-vs-python`` the baseline is instead this master's Python loop (``CONEDEA_C_STEPPER=0``) and
"this" its C loop (conedea.cosim.stepper), with one more case, ``typed without strings`` (the
Integer, Boolean and enumeration links, which the C loop covers; ``typed`` has a String and runs in
the Python loop in both). ``--timing``: only the C loop, on one Real link (and the speaker chain with
``--speaker``), with its component timing off, by CLOCK_MONOTONIC and by the time-stamp counter, in
turn (the times a step; the counter only where conedea.cosim.stepper.timing_mode allows it). Medians of ``--repeats`` runs (and their minimum, the least disturbed run
on a shared machine); the versions alternate within each repeat, the first of them too, so that
drifts of the machine hit both alike.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

from fmus.typed_blocks import build  # noqa: E402

import conedea.cosim.master as current  # noqa: E402

H = 1e-3
ALL_LINKS = [("y", "u"), ("count", "n"), ("odd", "b"), ("label", "s"), ("phase", "e"), ("phase", "m")]
TYPED_RECORD = [("src", "y"), ("src", "count"), ("src", "odd"), ("src", "label"), ("snk", "n_sum"), ("snk", "s_echo")]


def baseline_module(rev: str, folder: Path):
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:system/conedea/cosim/master.py"],
                          capture_output=True, text=True, check=True).stdout
    path = folder / "baseline_master.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("baseline_master", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["baseline_master"] = module  # (dataclasses look their module up)
    spec.loader.exec_module(module)
    return module


def pair(m, fmus, links):
    return m.SystemSpec("pair", (m.ComponentSpec("src", fmus["TypedSource"]), m.ComponentSpec("snk", fmus["TypedSink"])),
                        tuple(m.Connection(("src", a), ("snk", b)) for a, b in links))


@contextlib.contextmanager
def c_stepper(on: bool | None):
    """``CONEDEA_C_STEPPER`` for the sessions opened inside (None: as it is)."""
    old = os.environ.get("CONEDEA_C_STEPPER")
    if on is not None:
        os.environ["CONEDEA_C_STEPPER"] = "1" if on else "0"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("CONEDEA_C_STEPPER", None)
        else:
            os.environ["CONEDEA_C_STEPPER"] = old


def per_step(m, system, record, steps: int, h: float = H, c_loop: bool | None = None) -> tuple[float, float]:
    """Wall time a step, and the part of it outside the components' FMI calls (the master's own).
    ``c_loop``: True / False run this master's C / Python loop (None: the module as it is)."""
    with c_stepper(c_loop), m.CoSimulation(system).session(h, stop_time=None, record=record) as run:
        run.advance(min(steps, 1000))  # warm-up
        for comp in run._comps:
            comp.seconds = 0.0
        t = time.perf_counter()
        run.advance(steps)
        wall = time.perf_counter() - t
        return wall / steps, (wall - sum(run.component_seconds().values())) / steps


def speaker_chain():
    from conedea.cosim.speaker import fmu_directory, speaker_system
    from conedea_plant import default_parameters
    from conedea_plant.options import Options

    # a SystemSpec of this version; the earlier master reads the same fields
    return speaker_system(default_parameters().replace(n=5), "sine", {"V0": 1500.0, "Va": 600.0, "f": 1000.0},
                          Options(fmus="separate"), fmu_dir=fmu_directory(5))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default="b26d2bf", help="git revision of the earlier master (default b26d2bf)")
    ap.add_argument("--c-vs-python", action="store_true",
                    help="the baseline is this master's Python loop, 'this' its C loop")
    ap.add_argument("--steps", type=int, default=50000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--speaker", action="store_true", help="also the driver -> DEA -> radiator FMUs at n = 5, 48 kHz")
    ap.add_argument("--timing", action="store_true", help="the C loop's component timing: off, clock, counter")
    args = ap.parse_args()
    if args.timing:
        return timing(args)
    with tempfile.TemporaryDirectory() as tmp:
        fmus = build(Path(tmp))
        # (version, module, C loop): the baseline and this version
        if args.c_vs_python:
            versions, base_label = (("baseline", current, False), ("this", current, True)), "this master's Python loop"
        else:
            versions = (("baseline", baseline_module(args.baseline, Path(tmp)), None), ("this", current, None))
            base_label = f"master.py at {args.baseline}"
        cases = [("real (1 link, 1 column)", [("y", "u")], [("snk", "u_sum")], True),
                 ("real (1 link, 3 columns)", [("y", "u")], [("src", "y"), ("snk", "u_sum"), ("snk", "u")], True),
                 ("typed (6 links, 4 types)", ALL_LINKS, TYPED_RECORD, args.c_vs_python)]
        if args.c_vs_python:
            cases.append(("typed without strings", [link for link in ALL_LINKS if link != ("label", "s")],
                          [r for r in TYPED_RECORD if r[1] not in ("label", "s_echo")], True))
        speaker = speaker_chain() if args.speaker else None
        if speaker is not None:
            cases.append(("speaker separate n = 5", None, [("radiator", "p")], True))
        times = {(label, v[0]): [] for label, *_ in cases for v in versions}
        for r in range(args.repeats):
            order = versions[:: 1 if r % 2 == 0 else -1]  # who goes first alternates
            for label, links, record, both in cases:
                for version, m, c_loop in order:
                    if version == "baseline" and not both:
                        continue
                    if links is None:  # the speaker
                        times[(label, version)].append(per_step(m, speaker, record, 4800, 1.0 / 48000.0, c_loop))
                    else:
                        times[(label, version)].append(per_step(m, pair(m, fmus, links), record, args.steps, c_loop=c_loop))
        if speaker is not None:
            record = [("radiator", "p"), ("dea", "z_disc"), ("driver", "V")]
            a, b = (runs(m, speaker, record, c_loop) for _, m, c_loop in versions)
            same = a.dtype == b.dtype and all(np.array_equal(a[n], b[n]) for n in a.dtype.names)
            print(f"speaker separate n = 5, 480 steps: radiator.p, dea.z_disc, driver.V bit-identical in both: {same}")
        report(times, args, base_label)


TIMINGS = {0: "untimed", 1: "CLOCK_MONOTONIC", 2: "time-stamp counter"}


def timing(args) -> None:
    """The C loop's time a step with each way of timing the components, in turn in one session."""
    from conedea.cosim import stepper

    with tempfile.TemporaryDirectory() as tmp:
        fmus = build(Path(tmp))
        cases = [("real (1 link, 1 column)", pair(current, fmus, [("y", "u")]), [("snk", "u_sum")], H, args.steps)]
        if args.speaker:
            cases.append(("speaker separate n = 5", speaker_chain(), [("radiator", "p")], 1 / 48000, 4800))
        lib, why = stepper.library()
        if lib is None:
            raise SystemExit(f"no C loop: {why}")
        modes = [0, 1] + ([2] if stepper.timing_mode(lib) == 2 else [])
        print(f"the C loop's wall time a step [us], median (min) of {args.repeats} runs, the timings in turn")
        for label, system, record, h, steps in cases:
            times = {mode: [] for mode in modes}
            with c_stepper(True), current.CoSimulation(system).session(h, stop_time=None, record=record) as run:
                run.advance(min(steps, 1000))  # warm-up
                for _ in range(args.repeats):
                    for mode in modes:
                        run._stepper._plan.timed = mode
                        t = time.perf_counter()
                        run.advance(steps)
                        times[mode].append((time.perf_counter() - t) / steps)
            print(f"  {label:26s}" + "".join(f" | {TIMINGS[mode]}: {statistics.median(v) * 1e6:6.3f} ({min(v) * 1e6:6.3f})"
                                             for mode, v in times.items()))


def runs(m, system, record, c_loop):
    with c_stepper(c_loop):
        return m.CoSimulation(system).run(0.01, 1.0 / 48000.0, record=record)


def report(times: dict, args, base_label: str) -> None:
    print(f"per-step time [us], median (min) of {args.repeats} runs of {args.steps} steps (speaker: 4800); "
          f"baseline = {base_label}; 'master' = outside the FMI calls")
    for label in dict.fromkeys(k[0] for k in times):
        line = f"  {label:26s}"
        for part, what in ((0, "wall"), (1, "master")):
            base = [r[part] for r in times[(label, "baseline")]]
            this = [r[part] for r in times[(label, "this")]]
            line += f" | {what}: this {statistics.median(this) * 1e6:6.2f} ({min(this) * 1e6:6.2f})"
            if base:
                line += (f" baseline {statistics.median(base) * 1e6:6.2f} ({min(base) * 1e6:6.2f})"
                         f" ratio {statistics.median(this) / statistics.median(base):5.3f}")
        print(line)


if __name__ == "__main__":
    main()

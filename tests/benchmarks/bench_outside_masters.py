"""How fast conedea's FMUs run in masters we did not write, and how many of their doSteps Python
answers (the rest are answered in C by the compiled steps; not collected by pytest).

    PYTHONPATH=fmu_src:system python tests/benchmarks/bench_outside_masters.py [--seconds 0.25] [--runs 5]

Builds the n = 5 FMUs into a temporary folder, then, as medians over ``--runs`` runs of ``--seconds``
of simulated time:
- fmpy's ``simulate_fmu`` on the sine driver at 48 kHz (its points ``t0 + k dt``, its steps their
  differences, which differ from ``dt`` in the last bits);
- libcosim (``libcosimpy``) on the sine driver alone and on the chain driver -> DEA -> radiator, at
  20833 ns (48 kHz rounded to libcosim's integer nanoseconds; its steps are differences of
  ``n / 1e9`` too).
Each line gives the wall time per communication step and, per FMU, how many of its doSteps entered
the slave's Python ``do_step`` (counted in this process, where both masters load the FMUs).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

DRIVE = {"V0": 1500.0, "Va": 600.0, "f": 400.0}
H_NS = 20833
CHAIN = (("driver", "ConeDEADriverSine"), ("dea", "ConeDEADynamics"), ("radiator", "ConeDEARadiator"))
SIGNALS = [f"{s}[{k}]" for s in ("a_n", "S", "r_mid", "z_mid") for k in range(1, 6)] + ["z_disc", "v_disc"]
CALLS: dict[str, int] = {}


def count_python_steps() -> None:
    """Count the calls of ConedeaSlave.do_step by instance (the module is loaded by the first run)."""
    cls = sys.modules["conedea_fmu_common"].ConedeaSlave
    original = cls.do_step

    def counted(self, t, h):
        CALLS[self.instance_name] = CALLS.get(self.instance_name, 0) + 1
        return original(self, t, h)

    cls.do_step = counted


def fmpy_driver(fmus, seconds):
    from fmpy import simulate_fmu

    h = 1.0 / 48000.0
    t = time.perf_counter()
    simulate_fmu(str(fmus["ConeDEADriverSine"]), stop_time=seconds, output_interval=h, start_values=DRIVE,
                 fmi_type="CoSimulation", output=["V"])
    return time.perf_counter() - t, round(seconds / h)


def libcosim(fmus, seconds, components):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    ex = CosimExecution.from_step_size(step_size=H_NS)
    idx = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus[model]), instance_name=name))
           for name, model in CHAIN[:components]}
    vr = {name: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for name, i in idx.items()}
    for name, value in DRIVE.items():
        ex.real_initial_value(idx["driver"], vr["driver"][name], value)
    if components > 1:
        ex.connect_real_variables(idx["driver"], vr["driver"]["V"], idx["dea"], vr["dea"]["V"])
        for name in SIGNALS:
            ex.connect_real_variables(idx["dea"], vr["dea"][name], idx["radiator"], vr["radiator"][name])
    steps = round(seconds * 1e9 / H_NS)
    t = time.perf_counter()
    assert ex.simulate_until(target_time=steps * H_NS)
    return time.perf_counter() - t, steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=0.25, help="simulated time per run [s]")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args(argv)
    import build_fmu
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    cases = {"fmpy simulate_fmu, driver": lambda f: fmpy_driver(f, args.seconds),
             "libcosim, driver": lambda f: libcosim(f, args.seconds, 1),
             "libcosim, driver -> DEA -> radiator": lambda f: libcosim(f, args.seconds, 3)}
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {p.stem: p for p in build_fmu.build(elements=5, out=Path(tmp))}
        for run in cases.values():  # loads the slave module (and compiles what is not cached)
            run(fmus)
        count_python_steps()
        for label, run in cases.items():
            walls, calls = [], []
            for _ in range(args.runs):
                CALLS.clear()
                wall, steps = run(fmus)
                walls.append(wall / steps * 1e6)
                calls.append(dict(CALLS))
            shown = ", ".join(f"{k} {v} of {steps}" for k, v in sorted(calls[-1].items()))
            print(f"{label:38s} {statistics.median(walls):7.2f} us/step   Python doSteps: {shown}")


if __name__ == "__main__":
    main()

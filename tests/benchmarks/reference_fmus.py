"""By hand, not in CI: conedea's master on the Reference FMUs of the Modelica Association.

Build them first (from source, nothing downloaded; their code is not part of this repository):

    git clone https://github.com/modelica/Reference-FMUs /work/reffmus     # or any copy of it
    cmake -S /work/reffmus -B /work/reffmus/build2 -DFMI_VERSION=2 -DCMAKE_BUILD_TYPE=Release
    cmake --build /work/reffmus/build2                                     # FMUs in build2/fmus/

Run:  PYTHONPATH=fmu_src:system python tests/benchmarks/reference_fmus.py /work/reffmus/build2/fmus

Checks, each printed with its figures (exit status 1 if one fails):
- VanDerPol, BouncingBall, Dahlquist alone: every output recorded by the master equals fmpy's
  ``simulate_fmu`` with the same communication step, bit for bit;
- Stair (it asks to terminate when its counter reaches 10, in the step to t = 9 s): the run ends
  cleanly at t = 8.8 s (step 0.2 s) with every row kept, in memory and in the CSV file, the same rows
  as fmpy's (which adds one more at the slave's last successful time), ``end_reason`` says so;
- Feedthrough -> Feedthrough: the first instance's Float64, Int32, Boolean, String and Enumeration
  outputs connected to the second's inputs; the second's outputs recorded equal the start values
  given to the first's inputs at every row.
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description, simulate_fmu

from conedea.cosim.master import ComponentSpec, Connection, CoSimulation, SystemSpec

CASES = {"VanDerPol": (20.0, 0.01), "BouncingBall": (3.0, 0.01), "Dahlquist": (10.0, 0.1)}


def outputs(fmu: Path) -> list[str]:
    return [v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output"]


def alone(fmu: Path, stop: float, h: float, **kwargs):
    sim = CoSimulation(SystemSpec(fmu.stem, (ComponentSpec("m", fmu),)))
    res = sim.run(stop, h, record=[("m", n) for n in outputs(fmu)], **kwargs)
    return sim, res


def check_same_as_fmpy(fmu: Path, stop: float, h: float) -> bool:
    ref = simulate_fmu(str(fmu), stop_time=stop, output_interval=h, output=outputs(fmu))
    _, res = alone(fmu, stop, h)
    same = ref.size == res.size and all(np.array_equal(res[f"m.{n}"], ref[n]) for n in outputs(fmu))
    same = same and np.array_equal(res["time"], ref["time"])
    worst = max(float(np.max(np.abs(res[f"m.{n}"] - ref[n]))) for n in outputs(fmu)) if ref.size == res.size else None
    print(f"{fmu.stem:12s} {res.size} rows, outputs {outputs(fmu)}: equal to fmpy's simulate_fmu: {same} "
          f"(max |difference| {worst})")
    return same


def check_stair(fmu: Path, folder: Path) -> bool:
    out = folder / "stair.csv"
    sim, res = alone(fmu, 10.0, 0.2, output=out)
    with open(out, newline="") as f:
        on_disk = list(csv.reader(f))[1:]
    ref = simulate_fmu(str(fmu), stop_time=10.0, output_interval=0.2, output=["counter"])
    same = ref.size - 1 == res.size and np.array_equal(ref["counter"][:-1], res["m.counter"])
    ok = (sim.terminated_by == "m" and abs(res["time"][-1] - 8.8) < 1e-12 and len(on_disk) == res.size
          and same and list(res["m.counter"]) == [1 + int(t + 1e-9) for t in res["time"]])
    print(f"Stair        ended at t = {res['time'][-1]:.6g} s with {res.size} rows ({len(on_disk)} in the CSV), "
          f"counter {res['m.counter'][0]} .. {res['m.counter'][-1]}; fmpy's rows but its last: {same}; "
          f"end_reason: {sim.end_reason}")
    return ok


def check_feedthrough(fmu: Path) -> bool:
    given = {"Float64_continuous_input": 1.5, "Int32_input": 7, "Boolean_input": True, "String_input": "hello",
             "Enumeration_input": 2}
    pairs = [(name.replace("_input", "_output"), name) for name in given]
    system = SystemSpec("feedthrough", (ComponentSpec("a", fmu, given), ComponentSpec("b", fmu)),
                        tuple(Connection(("a", o), ("b", i)) for o, i in pairs))
    res = CoSimulation(system).run(1.0, 0.1, record=[("b", o) for o, _ in pairs])
    ok = True
    for o, i in pairs:
        column = res[f"b.{o}"]
        good = all(v == given[i] for v in column)
        ok &= good
        print(f"Feedthrough  a.{o} -> b.{i}: b.{o} = {column[0]!r} ({column.dtype}) at all {res.size} rows: {good}")
    return ok


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", help="the folder of the built Reference FMUs (build2/fmus)")
    folder = Path(parser.parse_args(argv).folder)
    ok = all([check_same_as_fmpy(folder / f"{name}.fmu", *setting) for name, setting in CASES.items()])
    with tempfile.TemporaryDirectory() as tmp:
        ok &= check_stair(folder / "Stair.fmu", Path(tmp))
    ok &= check_feedthrough(folder / "Feedthrough.fmu")
    print("all checks passed" if ok else "SOME CHECKS FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

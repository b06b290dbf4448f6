"""How long a conedea FMU takes to load in a fresh Python host (fmpy), with the same-version
``conedea_plant`` importable (numba's on-disk cache serves its kernels) and without it (the FMU's
bundled copy: copied once to a stable folder in the user's cache, where numba compiles its kernels at
the first load and reads them back at later ones). Not collected by pytest.

    python tests/benchmarks/bench_fmu_load.py [--runs 3] [--elements 5]

Builds the FMUs into a temporary folder (``conedea.cosim.fmu_build.build``), then, for each case and
run in turn, a fresh interpreter times ``ConeDEADynamics.fmu`` from extraction to the end of
initialisation (``fmi2ExitInitializationMode``: the core is imported and the static equilibrium at
``V = 1500 V`` solved) and one ``doStep`` at 48 kHz. The "bundled" cases hide every ``conedea_plant``
outside an FMU's ``resources/`` folder and the user's cache from the child's imports; each run gives
them a new, empty ``XDG_CACHE_HOME`` (and no ``NUMBA_CACHE_DIR``): "bundled, first" is the first load
there, "bundled, again" the next (another extraction of the same FMU). Prints the medians (and
minima) of wall and CPU time (the child's process time), and which core the FMU's log says it used.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

CHILD = r'''
import importlib.abc, importlib.machinery, json, sys, time
if sys.argv[2].startswith("bundled"):
    class OnlyBundled(importlib.abc.MetaPathFinder):
        """conedea_plant only from an FMU's resources/ folder."""
        def find_spec(self, name, path=None, target=None):
            if name != "conedea_plant":
                return None
            spec = importlib.machinery.PathFinder.find_spec(name, path)
            if spec is None or not ("resources" in (spec.origin or "") or "conedea/core" in (spec.origin or "")):
                raise ModuleNotFoundError(name)
            return spec
    sys.meta_path.insert(0, OnlyBundled())
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
w0, c0 = time.perf_counter(), time.process_time()
md = read_model_description(sys.argv[1])
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]),
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="dea")
fmu.instantiate(loggingOn=True, callbacks=None)
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.setReal([vr["V"]], [1500.0])
fmu.exitInitializationMode()
w1, c1 = time.perf_counter(), time.process_time()
fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1 / 48000)
w2, c2 = time.perf_counter(), time.process_time()
z = fmu.getReal([vr["z_disc"]])[0]
fmu.terminate()
fmu.freeInstance()
print(json.dumps({"load_wall": w1 - w0, "load_cpu": c1 - c0, "step_wall": w2 - w1, "step_cpu": c2 - c1,
                  "z_disc": z}))
'''


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--elements", type=int, default=5)
    args = ap.parse_args()
    sys.path[:0] = [str(ROOT / "system"), str(ROOT / "fmu_src")]
    from conedea.cosim.fmu_build import build

    cases = ("installed", "bundled, first", "bundled, again")
    with tempfile.TemporaryDirectory() as tmp:
        fmu = next(p for p in build(elements=args.elements, out=Path(tmp)) if p.name == "ConeDEADynamics.fmu")
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "fmu_src"), str(ROOT / "system")]))
        subprocess.run([sys.executable, "-c", CHILD, str(fmu), "installed"], env=env, check=True,
                       capture_output=True)  # warm numba's on-disk cache for the installed core
        results = {c: [] for c in cases}
        for run in range(args.runs):
            cache = {k: v for k, v in env.items() if k != "NUMBA_CACHE_DIR"}
            cache["XDG_CACHE_HOME"] = str(Path(tmp) / f"cache{run}")
            for case in cases:
                out = subprocess.run([sys.executable, "-c", CHILD, str(fmu), case],
                                     env=env if case == "installed" else cache, check=True,
                                     capture_output=True, text=True).stdout
                lines = out.strip().splitlines()
                origin = next((x.split("physics core", 1)[1].strip() for x in lines if "physics core" in x), "?")
                results[case].append(dict(json.loads(lines[-1]), origin=origin))
    load = os.getloadavg()[0]
    print(f"ConeDEADynamics.fmu, n = {args.elements}, fresh interpreter per run, medians (min) of {args.runs} "
          f"runs; load average {load:.1f} on {os.cpu_count()} CPUs")
    print(f"{'core':15s} {'load + init wall [s]':>22s} {'CPU [s]':>16s} {'first doStep [ms]':>18s}   z_disc [m]"
          "       the FMU's log")
    for case in cases:
        r = results[case]
        med = {k: statistics.median(x[k] for x in r) for k in ("load_wall", "load_cpu", "step_wall")}
        low = {k: min(x[k] for x in r) for k in ("load_wall", "load_cpu")}
        print(f"{case:15s} {med['load_wall']:12.2f} ({low['load_wall']:5.2f}) {med['load_cpu']:9.2f} ({low['load_cpu']:5.2f})"
              f" {1e3 * med['step_wall']:18.2f}   {r[0]['z_disc']:.12g}   {r[0]['origin']}")


if __name__ == "__main__":
    main()

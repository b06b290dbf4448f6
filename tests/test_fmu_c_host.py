"""The DEA FMU driven by a host that is not a Python process (tests/c_host/host.c), with no hand set-up:
no LD_PRELOAD, no PYTHONPATH (the FMU names libpython and records the build's site-packages), and
no abort at exit (the FMU binary's unload hook repaired, see conedea.cosim.fmu_binary).

``CONEDEA_C_HOST_RUNS`` (default 5) sets how many times the host runs; ``CONEDEA_C_HOST_RUNS=100
pytest tests/test_fmu_c_host.py`` is the long check.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def test_c_host_runs_the_dea_fmu_without_set_up_and_exits_cleanly(fmus, tmp_path):
    from fmpy import extract, read_model_description

    gcc = shutil.which("gcc") or shutil.which("cc")
    libpython = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")
    if gcc is None or not libpython.is_file() or libpython.suffix != ".so":
        pytest.skip("needs a C compiler and a shared libpython")
    host = tmp_path / "host"
    subprocess.run([gcc, "-O1", "-o", str(host), str(HERE / "c_host" / "host.c"), "-ldl"], check=True)
    path = fmus["ConeDEADynamics"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(path), str(tmp_path / "fmu"))
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.statics import equilibrium

    z_eq = equilibrium(ConeDEA(default_parameters()), 1500.0).z_disc
    runs = int(os.environ.get("CONEDEA_C_HOST_RUNS", "5"))
    failures = []
    for _ in range(runs):
        run = subprocess.run([str(host), unzipped, "ConeDEADynamics", md.guid, str(vr["V"]), str(vr["z_disc"])],
                             capture_output=True, text=True, env=env, timeout=300)
        lines = dict(line.split(" ", 1) for line in run.stdout.splitlines() if " " in line)
        if run.returncode != 0 or lines.get("status") != "0":
            failures.append(f"rc {run.returncode}: {(run.stdout + run.stderr)[-300:]}")
            continue
        assert float(lines["initial"]) == pytest.approx(z_eq, abs=1e-12)
        assert float(lines["final"]) > float(lines["initial"])  # 2000 V pulls the disc further out
    assert not failures, f"{len(failures)} of {runs} runs failed:\n" + "\n".join(failures[:3])

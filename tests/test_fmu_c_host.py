"""The DEA FMU driven by a host that is not a Python process (tests/c_host/host.c)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent


@pytest.mark.slow
def test_c_host_runs_the_dea_fmu(fmus, tmp_path):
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
    site = str(Path(np.__file__).resolve().parents[1])
    env = dict(os.environ, LD_PRELOAD=str(libpython),
               PYTHONPATH=os.pathsep.join([site, str(HERE.parent / "fmu_src")]))
    run = subprocess.run([str(host), unzipped, "ConeDEADynamics", md.guid, str(vr["V"]), str(vr["z_disc"])],
                         capture_output=True, text=True, env=env, timeout=300)
    lines = dict(line.split(" ", 1) for line in run.stdout.splitlines() if " " in line)
    assert lines.get("status") == "0", run.stdout + run.stderr
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.statics import equilibrium

    z0 = float(lines["initial"])
    assert z0 == pytest.approx(equilibrium(ConeDEA(default_parameters()), 1500.0).z_disc, abs=1e-12)
    assert float(lines["final"]) > z0  # 2000 V pulls the disc further out
    # Known, outside conedea: the process may abort at exit, after every FMI call returned OK, when
    # pythonfmu 0.7 finalises an interpreter that imported numpy (rc 134 "free(): corrupted
    # unsorted chunks"; a pythonfmu FMU that only calls numpy.sqrt does the same)
    assert run.returncode in (0, -6, 134)

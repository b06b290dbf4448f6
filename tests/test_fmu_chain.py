"""Driver -> DEA -> radiator FMUs in one process, against the same chain run in-process."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from conedea_plant import ConeDEA, default_parameters, drives
from conedea_plant.integrator import DeaIntegrator, output_size
from conedea_plant.statics import equilibrium
from conedea_plant.streaming import StreamingRadiator

H48 = 1.0 / 48000.0


def test_chain_equals_in_process_chain(slave_factory, fmus):
    n, steps = 5, 240  # 5 ms: the sound has arrived (delay ~ 140 steps)
    drv = slave_factory(fmus["ConeDEADriverSine"], {"V0": 1500.0, "Va": 100.0, "f": 1000.0})
    dea = slave_factory(fmus["ConeDEADynamics"], {"V": drv.get(["V"])[0]})
    rad = slave_factory(fmus["ConeDEARadiator"], {})
    links = [f"{k}[{j}]" for k in ("a_n", "S", "r_mid", "z_mid") for j in range(1, n + 1)] + ["z_disc", "v_disc"]
    p_fmu = []
    for _ in range(steps):  # a Jacobi master: every block steps with the others' outputs at t_k
        V = drv.get(["V"])[0]
        y = dea.get(links)
        dea.set({"V": V})
        rad.set(dict(zip(links, y)))
        for s in (drv, dea, rad):
            s.step(H48)
        p_fmu.append(rad.get(["p"])[0])

    model = ConeDEA(default_parameters())
    eq = equilibrium(model, 1500.0)
    it = DeaIntegrator(model, eq.q, rtol=1e-4, h_max=1e-3, method="esdirk3")
    it.state.a[:] = it.acceleration(eq.q, np.zeros(model.N), 1500.0, 0.0)
    radiator = StreamingRadiator(n, 1.0, 1.2, 343.0)
    y = np.empty(output_size(n))
    it.plant_outputs(y)
    p_in = []
    for k in range(steps):
        t = k * H48
        V = drives.sine(t, 1500.0, 100.0, 1000.0)
        e0 = 4 * n
        _, p = radiator.push(t, t + H48, y[0:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:4 * n],
                             y[e0 + (n + 1) + n], y[e0 + 3 * (n + 1) + n])
        it.step(H48, V)
        it.plant_outputs(y)
        p_in.append(p)
    p_fmu, p_in = np.array(p_fmu), np.array(p_in)
    assert np.max(np.abs(p_in)) > 1e-3  # sound arrived (a 100 V drive gives ~ 0.1 Pa at 1 m)
    # the same compiled kernels on the same inputs: identical up to the FMI round trip (exact
    # doubles), so the only differences are round-off
    assert np.max(np.abs(p_fmu - p_in)) <= 1e-12 * np.max(np.abs(p_in))


@pytest.mark.slow
def test_fmu_runs_with_a_different_core_imported(fmus, tmp_path):
    """A host that already imported another conedea_plant: the FMU uses its bundled copy."""
    fake = tmp_path / "conedea_plant"
    fake.mkdir()
    (fake / "__init__.py").write_text("__version__ = '0.0-other'\n")
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        import conedea_plant
        assert conedea_plant.__version__ == '0.0-other'
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from conftest import Slave
        s = Slave({str(fmus['ConeDEADynamics'])!r}, {{'V': 1500.0}})
        s.step(1 / 48000)
        print(s.get(['z_disc'])[0])
        print([m for m in s.messages if 'physics core' in m][0])
        s.close()  # the FMI life cycle ends with fmi2FreeInstance
        # pythonfmu 0.7 can abort in the interpreter's finalisation after a second core was loaded
        # (docs/fmu.md, "known problem"): end as a host that must exit cleanly does, with _exit
        sys.stdout.flush()
        import os
        os._exit(0)
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    z, origin = out.stdout.strip().splitlines()[-2:]
    assert float(z) == pytest.approx(equilibrium(ConeDEA(default_parameters()), 1500.0).z_disc, abs=1e-8)
    assert "bundled copy" in origin

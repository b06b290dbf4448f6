"""Shared helpers of the test suite: finite differences, random admissible configurations, the
default speaker, and the FMUs built once per test session into a temporary folder."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

# progress lines (after 5 s on a non-terminal) would interleave with the stderr that tests read
os.environ.setdefault("CONEDEA_PROGRESS", "0")

ROOT = Path(__file__).resolve().parents[1]


def fd_derivative(fun, x, step):
    """Fourth-order central difference of ``fun`` (scalar or vector valued) at ``x``: columns d/dx_i.

    Truncation error O(step^4), round-off O(eps |f| / step): with step ~ 1e-6 of the scale of x the
    result is good to about 1e-9 relative, an independent reference for analytic derivatives.
    """
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = step
        cols.append((-np.asarray(fun(x + 2 * e)) + 8 * np.asarray(fun(x + e))
                     - 8 * np.asarray(fun(x - e)) + np.asarray(fun(x - 2 * e))) / (12 * step))
    return np.stack(cols, axis=-1)


def equibiaxial_psi_1(p):
    """dPsi/dlambda_1 of Eq. 16 at lambda_1 = lambda_2 = lambda_p, written out by hand (an
    independent reference for the kernels): I - 3 = 2 l^2 + l^-4 - 3, dI/dl_1 = 2 l - 2 l^-5."""
    lam = p.lambda_p
    x = 2 * lam**2 + lam**-4 - 3
    return (p.C10 + 2 * p.C20 * x + 3 * p.C30 * x**2) * (2 * lam - 2 * lam**-5)


def radau_from_periodic_state(model, sol, volts, frequency):
    """Integrate Eq. 10 (scipy Radau, analytic Jacobian, rtol 1e-10) for one period from the
    harmonic-balance state ``sol`` at t = 0; the result is sampled at T/3 and T (an independent
    check that the steady state is an orbit)."""
    from scipy.integrate import solve_ivp

    x0 = np.concatenate([sol.coordinates(np.array([0.0]))[0], sol.rates(np.array([0.0]))[0]])
    T = 1 / frequency
    run = solve_ivp(lambda t, x: model.rhs(t, x, (volts(t), 0.0)), (0, T), x0, method="Radau",
                    jac=lambda t, x: model.rhs_jacobian(t, x, (volts(t), 0.0)).toarray(),
                    rtol=1e-10, atol=1e-13, t_eval=[T / 3, T])
    assert run.success
    return run


def random_configuration(model, rng, z_disc=0.012, noise=0.15):
    """A straight cone with the disc at ``z_disc`` and every free coordinate perturbed at random by
    ``noise`` times the element length: non-symmetric, but no element folded over."""
    q = model.cone_state(z_disc)
    h = (model.params.r_o - model.params.r_i) / model.n
    q = q + noise * h * rng.uniform(-1.0, 1.0, model.N)
    assert model.geometry_problem(q) is None
    return q


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def table1():
    from conedea_plant import default_parameters  # imported here: subprocess tests import Slave alone

    return default_parameters()


@pytest.fixture(scope="session")
def model5(table1):
    from conedea_plant import ConeDEA

    return ConeDEA(table1)



@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """``{model name: path}`` of every FMU, built with n = 5 elements."""
    sys.path.insert(0, str(ROOT))
    import build_fmu

    out = tmp_path_factory.mktemp("fmu")
    paths = build_fmu.build(elements=5, out=out)
    return {p.stem: p for p in paths}


@pytest.fixture(scope="module")
def fmu_env(fmus):
    """Point the speaker system at the session's FMU build (n = 5)."""
    folder = next(iter(fmus.values())).parent
    (folder.parent / "n5").exists() or (folder.parent / "n5").symlink_to(folder)
    mp = pytest.MonkeyPatch()
    mp.setenv("CONEDEA_FMU_DIR", str(folder.parent))
    yield folder
    mp.undo()


class Slave:
    """A minimal FMI 2.0 co-simulation loop over ``fmpy.fmi2.FMU2Slave`` for the tests."""

    def __init__(self, path, start_values=None, instance_name="inst", t0=0.0, logging=True,
                 unzipdir=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.unzipdir = unzipdir or extract(str(path))
        self.messages: list[str] = []

        def logger(component, instance, status, category, message):
            self.messages.append(message.decode())

        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy import calloc, free

        self._callbacks = fmi2CallbackFunctions()  # kept alive as long as the instance
        self._logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu.instantiate(loggingOn=logging, callbacks=self._callbacks)
        self._init(start_values or {}, t0)

    def _init(self, start_values, t0):
        self.fmu.setupExperiment(startTime=t0)
        self.fmu.enterInitializationMode()
        self.set(start_values)
        self.fmu.exitInitializationMode()
        self.t = t0

    def set(self, values):
        for name, value in values.items():
            kind = self.types[name]
            if kind == "Real":
                self.fmu.setReal([self.vr[name]], [float(value)])
            elif kind in ("Integer", "Enumeration"):
                self.fmu.setInteger([self.vr[name]], [int(value)])
            elif kind == "Boolean":
                self.fmu.setBoolean([self.vr[name]], [bool(value)])
            else:
                self.fmu.setString([self.vr[name]], [str(value)])

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


@pytest.fixture
def slave_factory():
    made = []

    def make(*args, **kwargs):
        s = Slave(*args, **kwargs)
        made.append(s)
        return s

    yield make
    for s in made:
        try:
            s.close()
        except Exception:
            pass


def radiator_inputs(k: int, h: float = 1.0 / 48000.0) -> dict:
    """The radiator FMU's inputs at step ``k``: the element motion of a breathing cone at 1 kHz
    (plausible magnitudes, no physics needed)."""
    import math

    n = 5
    s = math.sin(2 * math.pi * 1000.0 * k * h)
    values = {}
    for j in range(1, n + 1):
        values[f"a_n[{j}]"] = 50.0 * s * j / n
        values[f"S[{j}]"] = 1e-4 * (1.0 + 0.1 * j)
        values[f"r_mid[{j}]"] = 0.01 + 0.004 * j
        values[f"z_mid[{j}]"] = 0.01 * (1.0 - j / (n + 1)) + 1e-6 * s
    values["z_disc"] = 0.0107 + 1e-6 * s
    values["v_disc"] = 6e-3 * math.cos(2 * math.pi * 1000.0 * k * h)
    return values


@pytest.fixture(scope="module")
def blocks(tmp_path_factory):
    """``{name: path}`` of the pythonfmu test blocks (tests/fmus/test_blocks_src.py): a sine source
    and an integrator."""
    from pythonfmu import FmuBuilder

    from fmus.test_blocks_src import INTEGRATOR, SOURCE

    out = tmp_path_factory.mktemp("blocks")
    paths = {}
    for name, src in (("test_sine_source", SOURCE), ("test_integrator", INTEGRATOR)):
        script = out / f"{name}.py"
        script.write_text(src.format(name=name))
        paths[name] = FmuBuilder.build_FMU(script, dest=out)
    return paths


@pytest.fixture(scope="module")
def typed_fmus(tmp_path_factory):
    """The C test FMUs of every FMI 2.0 type (tests/fmus/typed_blocks.c); skipped without a compiler."""
    from fmus.typed_blocks import build

    try:
        return build(tmp_path_factory.mktemp("typed"))
    except FileNotFoundError as exc:
        pytest.skip(str(exc))


def run(capsys, *argv):
    """``conedea *argv`` in-process: ``(exit status, stdout, stderr)``."""
    from conedea.cli import main

    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, out, err, fragment):
    """Status 2, nothing on stdout, one line on stderr naming the problem, no traceback."""
    assert code == 2, err
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("conedea: error: ") and "Traceback" not in err
    assert fragment in lines[0], lines[0]


def unprivileged() -> tuple[list[str], str]:
    """A prefix that runs a command as a user to whom file permissions apply (``nobody`` when we are
    root, as in CI: root writes into a folder of mode 0555), or the reason there is none."""
    import os
    import shutil

    if os.geteuid() != 0:
        return [], ""
    if shutil.which("setpriv"):
        return ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"], ""
    if shutil.which("runuser"):
        return ["runuser", "-u", "nobody", "--"], ""
    return [], "running as root without setpriv or runuser, no user to whom the folder's permissions apply"

"""Instances are independent and thread-safe: an instance's results are bit-identical whatever other
instances in the process do (stepped, read, or created in other threads), and a fresh process that
creates its first instances in two threads at once imports the physics core once (it failed with
``module 'numba' has no attribute 'core'``) and exits cleanly."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading

import numpy as np

from conftest import Slave

H = 1.0 / 48000.0
STEPS = 120


def run(slave, phase, out, other=None):
    for k in range(STEPS):
        slave.set({"V": 1500.0 + 500.0 * np.sin(2 * np.pi * 700.0 * k * H + phase)})
        slave.step(H)
        out.append(slave.get(["z_disc", "a_n[1]", "i"]))
        if other is not None:  # another instance read between this one's steps
            other.get(["z_disc", "a_n[3]", "C"])


def test_results_do_not_depend_on_other_instances(fmus):
    path = fmus["ConeDEADynamics"]
    alone = []
    s = Slave(path, {"V": 1500.0}, instance_name="alone")
    run(s, 0.0, alone)
    s.close()
    # interleaved with a second instance that is read between every step
    a, b = Slave(path, {"V": 1500.0}, instance_name="a"), Slave(path, {"V": 2200.0}, instance_name="b")
    mixed = []
    run(a, 0.0, mixed, other=b)
    assert mixed == alone
    # two instances stepped from two threads at once
    results = {0: [], 1: []}
    c = Slave(path, {"V": 1500.0}, instance_name="c")
    threads = [threading.Thread(target=run, args=(x, 0.0, results[i])) for i, x in enumerate((b, c))]
    b.fmu.reset()
    b._init({"V": 1500.0}, 0.0)
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results[0] == alone and results[1] == alone
    for x in (a, b, c):
        x.close()


SCRIPT = textwrap.dedent("""
    import sys, threading
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path = sys.argv[1]
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out, errors = {}, []

    def work(i):
        try:
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), instanceName=f"t{i}",
                            modelIdentifier=md.coSimulation.modelIdentifier)
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setReal([vr["V"]], [1500.0 + 100 * i])
            fmu.exitInitializationMode()
            for k in range(20):
                fmu.doStep(k / 48000.0, 1 / 48000.0)
            out[i] = fmu.getReal([vr["z_disc"]])[0]
            fmu.terminate()
            fmu.freeInstance()
        except Exception as exc:
            errors.append(repr(exc))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    print("errors", errors)
    print("z", out.get(0), out.get(1))
""")


def test_first_instances_created_in_two_threads_at_once(fmus, tmp_path):
    script = tmp_path / "two_threads.py"
    script.write_text(SCRIPT)
    for _ in range(3):
        run_ = subprocess.run([sys.executable, str(script), str(fmus["ConeDEADynamics"])],
                              capture_output=True, text=True, timeout=300)
        assert run_.returncode == 0, run_.stdout + run_.stderr[-2000:]
        assert "errors []" in run_.stdout, run_.stdout + run_.stderr[-2000:]
        z = [float(x) for x in run_.stdout.split("z ")[1].split()]
        assert z[1] > z[0] > 0.01  # each at its own voltage

"""fmi2DoStep answered by a compiled step in conedea's FMI front (conedea_plant.native), the driver
FMUs' block ahead (conedea_plant.ahead) and the fused speaker's step: the same doubles as the Python
step (``CONEDEA_FMU_FAST=0``, every step in Python) over runs that refill the driver's block and grow
the speaker's history, through refused steps, saved and restored FMU states and a reset; and the
compiled step really takes the steps (Python's doStep is not entered).
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

H = 1.0 / 48000.0
DISCARD, ERROR = 2, 3
DRIVERS = {
    "ConeDEADriverSine": {"V0": 1500.0, "Va": 600.0, "f": 400.0, "t_start": 1e-3},
    "ConeDEADriverSqrtSine": {"V0": 1500.0, "Va": 600.0, "f": 2000.0},
    "ConeDEADriverSweep": {"V0": 1500.0, "Va": 600.0, "f_start": 100.0, "f_stop": 10000.0, "duration": 0.04,
                           "mapping": 2},
    "ConeDEADriverTwoTone": {"V0": 1500.0, "Va": 600.0, "f1": 250.0, "f2": 2125.0},
}


@pytest.fixture
def python_steps(monkeypatch, fmus):
    """Counts the calls of the slaves' Python doStep (ConedeaSlave.do_step, in this process)."""
    fmus  # noqa: B018 (the FMUs exist: their slave module is imported once an instance is made)
    calls = {}

    def install():
        cls = sys.modules["conedea_fmu_common"].ConedeaSlave
        original = cls.do_step

        def counted(self, t, h):
            calls[self.instance_name] = calls.get(self.instance_name, 0) + 1
            return original(self, t, h)

        monkeypatch.setattr(cls, "do_step", counted)

    return calls, install


def _pair(path, start, monkeypatch, slave_factory, **kw):
    monkeypatch.setenv("CONEDEA_FMU_FAST", "0")
    slow = slave_factory(path, start, instance_name="slow", **kw)
    monkeypatch.delenv("CONEDEA_FMU_FAST")
    fast = slave_factory(path, start, instance_name="fast", **kw)
    slow.name, fast.name = "slow", "fast"
    return slow, fast


def _step(s, t, h=H):
    """doStep at ``t``: True if it was taken, False if it was refused (fmi2Error) or discarded."""
    try:
        s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return True
    except FMICallException as exc:
        assert exc.status in (DISCARD, ERROR)
        return False


def _bits(x):
    return np.asarray(x, dtype=float).view(np.int64)


@pytest.fixture
def wav_start(tmp_path):
    """A WAV file of 8 kHz noise (0.4 s: 3200 frames) for the WAV driver."""
    from scipy.io import wavfile

    path = tmp_path / "noise.wav"
    samples = np.random.default_rng(5).uniform(-0.9, 0.9, 3200)
    wavfile.write(path, 8000, (samples * 32767).astype(np.int16))
    return {"V0": 1500.0, "Va": 600.0, "file": str(path), "mapping": 1, "t_start": 2e-3}


@pytest.mark.parametrize("model", [*DRIVERS, "ConeDEADriverWav"])
def test_driver_block_gives_the_python_steps_bits(model, fmus, monkeypatch, slave_factory, python_steps,
                                                  wav_start):
    from conedea_plant import drives

    calls, install = python_steps
    start = DRIVERS.get(model, wav_start)
    slow, fast = _pair(fmus[model], start, monkeypatch, slave_factory)
    install()
    drive = next(c for c in drives.FMU_DRIVES.values() if c.fmu_model == model)(**start)
    V = {slow: [], fast: []}
    state = {}
    for k in range(2600):
        t = k * H
        for s in (slow, fast):
            if k == 700:  # refused: a time that is not where the last step ended, a NaN step
                assert not _step(s, t + 5 * H) and not _step(s, t, math.nan)
            if k == 1500:
                state[s] = s.fmu.getFMUstate()
            assert _step(s, t)
            V[s].append(s.get(["V"])[0])
    assert (_bits(V[slow]) == _bits(V[fast])).all()
    # the drive's scalar voltage(t + h), the same doubles
    assert (_bits(V[fast]) == _bits([drive.voltage(k * H + H) for k in range(2600)])).all()
    # back to k = 1500 and on again: the same values (the block is filled again)
    for s in (slow, fast):
        s.fmu.setFMUstate(state[s])
        again = []
        for k in range(1500, 1600):
            assert _step(s, k * H)
            again.append(s.get(["V"])[0])
        assert (_bits(again) == _bits(V[s][1500:1600])).all()
    assert calls["slow"] == 2600 + 2 + 100
    assert calls["fast"] <= 12, calls  # the block's fills, the refused steps; the rest in C
    for s in (slow, fast):  # reset: as new
        s.fmu.reset()
        s._init(start, 0.0)
        assert (_bits([_step(s, k * H) and s.get(["V"])[0] for k in range(50)]) == _bits(V[s][:50])).all()


def _grid(rule, count):
    """The points and steps of a master of ``rule``: fmpy's simulate_fmu (points ``t0 + k dt``, steps
    their differences), libcosim (integer nanoseconds: points ``n / 1e9``, steps their differences) and
    a loop that adds its step up."""
    if rule == "fmpy":
        points = [0.0 + k * H for k in range(count + 1)]
    elif rule == "libcosim":
        points = [k * 20833 / 1e9 for k in range(count + 1)]  # (libstdc++'s duration_cast divides by 1e9)
    else:
        points = [0.0]
        for _ in range(count):
            points.append(points[-1] + H)
    return [(a, b - a if rule != "sums" else H) for a, b in zip(points, points[1:])]


@pytest.mark.parametrize("rule", ["fmpy", "libcosim", "sums"])
def test_driver_block_learns_the_masters_points_and_steps(rule, fmus, monkeypatch, slave_factory, python_steps):
    """Masters whose steps differ from one another in the last bits (fmpy, libcosim) get V(t + h) for
    their own t + h, to the bit, and are served from the block, not by Python, once their rule is
    learnt."""
    from conedea_plant import drives

    calls, install = python_steps
    start = DRIVERS["ConeDEADriverSine"]
    fast = slave_factory(fmus["ConeDEADriverSine"], start, instance_name="fast")
    install()
    drive = drives.FMU_DRIVES["sine"](**start)
    steps = _grid(rule, 2600)
    if rule != "sums":
        assert len({h for _, h in steps}) > 1  # the steps do differ
    V = []
    for t, h in steps:
        assert _step(fast, t, h)
        V.append(fast.get(["V"])[0])
    assert (_bits(V) == _bits([drive.voltage(t + h) for t, h in steps])).all()
    assert calls["fast"] <= 8, calls


@pytest.mark.parametrize("mapping", [1, 2])
def test_vectorised_voltages_are_the_scalar_voltages(mapping, tmp_path, monkeypatch):
    """Every drive's ``voltages(array)`` (what the driver's block holds) equals ``voltage(t)`` bit for
    bit; the WAV file through a window of 256 frames, the block's points crossing its edges."""
    from scipy.io import wavfile

    from conedea_plant import drives
    from conedea_plant.drives import wav

    monkeypatch.setattr(wav, "WINDOW", 256)
    path = tmp_path / "noise.wav"
    wavfile.write(path, 11025, np.random.default_rng(7).uniform(-0.9, 0.9, (3000, 2)).astype(np.float32))
    settings = {**{m: DRIVERS[m] for m in DRIVERS},
                "ConeDEADriverWav": {"V0": 1500.0, "Va": 600.0, "file": str(path), "t_start": 1e-3}}
    t = np.arange(16000) * H + H
    for cls in drives.FMU_DRIVES.values():
        values = dict(settings[cls.fmu_model])
        if "mapping" in {s.symbol for s in cls.all_settings()}:
            values["mapping"] = mapping
        block = np.concatenate([cls(**values).voltages(t[i:i + 1000]) for i in range(0, t.size, 1000)])
        scalar = cls(**values)
        assert (_bits(block) == _bits([scalar.voltage(x) for x in t])).all(), cls.name


SPEAKER_CASES = {
    "paper": {"V": 1500.0},
    "far_receptor": {"V": 1500.0, "h_r": 3.0},  # a sound delay of 420 steps: the history grows
    "rc_line": {"V": 1500.0, "R_sq": 1e6, "R_s": 1e3},
    "air_loading_off_axis": {"V": 1500.0, "air_loading": True, "theta": 30.0, "disc_radiation": True},
    "breakdown_check": {"V": 1500.0, "E_b": 1e7},  # E_b > 0: every step in Python (its warning)
}
SPEAKER_STEPS = 1400


def _speaker_run(s, names, k0, k1, log, state=None):
    """Steps k0 .. k1 - 1 at V = 1.5 kV + 600 V sin(2 pi 1 kHz t); at k = 300 V is NaN (refused), at
    k = 500 a time mismatch (refused), at k = 700 V = 5 kV (the DEA loses tension: discarded), at
    k = 900 the FMU state is saved. Each step's outputs (and E_peak) and whether it was taken go into
    ``log``, and the log messages of the failed steps."""
    for k in range(k0, k1):
        t = k * H
        if k == 300:
            s.fmu.setReal([s.vr["V"]], [math.nan])
            log.append(("nan", _step(s, t)))
        if k == 500:
            log.append(("mismatch", _step(s, t + 3 * H)))
        if k == 700:  # (with the RC line the step is taken: back to where it was)
            before = s.fmu.getFMUstate()
            s.fmu.setReal([s.vr["V"]], [5000.0])
            count = len(s.messages)
            log.append(("tension", _step(s, t), [m.replace(s.name, "") for m in s.messages[count:]]))
            s.fmu.setFMUstate(before)
            s.fmu.freeFMUstate(before)
        if k == 900 and state is not None:
            state.append(s.fmu.getFMUstate())
        s.fmu.setReal([s.vr["V"]], [1500.0 + 600.0 * math.sin(2 * math.pi * 1000.0 * t)])
        log.append((k, _step(s, t), tuple(_bits(s.get(names)))))


@pytest.mark.parametrize("case", list(SPEAKER_CASES))
def test_fused_speaker_fast_step_gives_the_python_steps_bits(case, fmus, monkeypatch, slave_factory, python_steps):
    calls, install = python_steps
    slow, fast = _pair(fmus["ConeDEASpeaker"], SPEAKER_CASES[case], monkeypatch, slave_factory)
    install()
    names = [v.name for v in fast.md.modelVariables if v.type == "Real" and v.causality == "output"]
    logs, states = {}, {}
    for s in (slow, fast):
        logs[s], states[s] = [], []
        _speaker_run(s, names, 0, SPEAKER_STEPS, logs[s], states[s])
    assert logs[slow] == logs[fast]
    taken = [e for e in logs[fast] if isinstance(e[0], int)]
    assert all(e[1] for e in taken), [(e[0], fast.messages[-3:]) for e in taken if not e[1]][:3]
    assert ("nan", False) in logs[fast] and ("mismatch", False) in logs[fast]
    (tension,) = [e for e in logs[fast] if e[0] == "tension"]
    if case != "rc_line":
        assert not tension[1] and len(tension[2]) == 1 and "loss of tension" in tension[2][0], tension
    assert len({e[2] for e in taken}) == len(taken)  # every step moved something
    peaks = [e[2][names.index("E_peak")] for e in taken]  # E_peak follows the drive (not a stale value)
    assert len(set(peaks)) > 0.9 * len(peaks)
    # back to k = 900 and on again: the same outputs (the history, p, E_peak's ends, the clock)
    for s in (slow, fast):
        s.fmu.setFMUstate(states[s][0])
        again = []
        _speaker_run(s, names, 900, 1000, again)
        assert again == [e for e in logs[s] if isinstance(e[0], int) and 900 <= e[0] < 1000]
    assert calls["slow"] == SPEAKER_STEPS + 3 + 100
    if case == "breakdown_check":
        assert calls["fast"] == calls["slow"]
        assert any("reaches the dielectric strength" in m for m in fast.messages)
    else:  # the refused and failed steps (3) and the history's growth (twice, far receptor); the rest in C
        assert calls["fast"] <= 5, calls
    for s in (slow, fast):  # reset: as new
        s.fmu.reset()
        s._init(SPEAKER_CASES[case], 0.0)
        again = []
        _speaker_run(s, names, 0, 50, again)
        assert again == [e for e in logs[s] if isinstance(e[0], int) and e[0] < 50]


@pytest.mark.parametrize("model", ["ConeDEASpeaker", "ConeDEADriverSine"])
def test_no_compiled_step_after_terminate(model, fmus, slave_factory):
    """fmi2Terminate takes the compiled step back: a later doStep is refused (by Python, with its
    message), not taken."""
    s = slave_factory(fmus[model], {"V": 1500.0} if model == "ConeDEASpeaker" else DRIVERS[model])
    for k in range(20):
        assert _step(s, k * H)
    s.fmu.terminate()
    count = len(s.messages)
    assert not _step(s, 20 * H)
    assert any("not in its stepping mode" in m for m in s.messages[count:]), s.messages[count:]
    s.fmu.terminate = lambda: None  # (terminated already: the fixture's close)

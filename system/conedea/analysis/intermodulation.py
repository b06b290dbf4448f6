r"""Intermodulation (modulation) distortion of the on-axis pressure under the two-tone drive
(:mod:`conedea_plant.drives.twotone`): a low tone ``f1`` of amplitude ``Va1`` and a high tone ``f2``
of amplitude ``Va2 = Va1 / ratio`` (4:1 by default) on the bias ``V0``.

Definition (IEC 60268-5, modulation distortion of the n-th order, here n = 2 and 3): with ``P(f)`` the
amplitude [Pa] of the pressure's component at ``f`` in the steady state,

    d2  = (P(f2 - f1)   + P(f2 + f1))   / P(f2)          (second order: side-bands f2 +- f1)
    d3  = (P(f2 - 2 f1) + P(f2 + 2 f1)) / P(f2)          (third order: side-bands f2 +- 2 f1)
    imd = d2 + d3 = sum_{k=1,2} (P(f2 - k f1) + P(f2 + k f1)) / P(f2)      (a fraction, not percent)

The steady state repeats with the common period ``T = 1/f0`` of both tones (``f2/f1 = p/q`` in lowest
terms, ``f0 = f1/q``, :func:`~conedea_plant.drives.twotone.common_frequency`), so every component is a
harmonic of ``f0``: ``P(f) = P_{f/f0}`` of the least-squares harmonics of one period (Eq. 20's fit).
The analysis needs ``f2 > 2 f1`` (the side-band ``f2 - 2 f1`` above zero) and ``f2/f1`` not an integer
(else the side-bands fall on harmonics ``m f1`` of the low tone, which are no intermodulation).

Two methods: the periodic (harmonic-balance) solver over the common period, with a Fourier series of
``H = ceil(1.6 (f2 + 2 f1) / f0)`` harmonics of ``f0`` by default (as the THD's 16 harmonics carry its
10 analysed ones), and the co-simulation of the two-tone driver FMU with the DEA and radiator FMUs,
run until the side-bands stop changing.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from conedea_plant import ConeDEA, ConedeaError, Parameters, drives
from conedea_plant.distortion import Harmonics, harmonics as fit_harmonics
from conedea_plant.drives.twotone import TwoTone, common_frequency
from conedea_plant.options import Options
from conedea_plant.periodic import periodic_steady_state

#: the periodic solver's series: this many times the highest analysed harmonic of f0 (16 / 10 for the THD)
SERIES_FACTOR = 1.6
SIDEBANDS = ((-2, "f2-2f1"), (-1, "f2-f1"), (1, "f2+f1"), (2, "f2+2f1"))


class ImdError(ConedeaError, ValueError):
    """Bad settings of an intermodulation computation."""


@dataclass(frozen=True)
class ImdPoint:
    bias_V: float
    amplitude_V: float
    f1_hz: float
    f2_hz: float
    ratio: float
    imd: float  # d2 + d3
    d2: float
    d3: float
    sidebands_pa: dict[str, float]  # "f2-2f1", "f2-f1", "f2+f1", "f2+2f1" -> P [Pa]
    tones_pa: dict[str, float]  # "f1", "f2" -> P [Pa]
    method: str
    settings: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    to_dict = as_dict


def two_tone_drive(bias: float, amplitude: float, f1: float, f2: float, ratio: float = 4.0) -> TwoTone:
    """The checked two-tone drive of an IMD point (the drive's checks, then the analysis's)."""
    values = {"bias": bias, "amplitude": amplitude, "f1": f1, "f2": f2, "ratio": ratio}
    problems = TwoTone.problems(values, "key")
    for key in ("bias", "amplitude"):
        if drives.is_number(values[key]) and values[key] == 0:
            problems.append(f"{key} = {float(values[key])!r} V violates {key} > 0 (the IMD needs the tone f2)")
    if not problems and f2 <= 2 * f1:
        problems.append(f"f2 = {float(f2)!r} Hz violates f2 > 2 f1 = {2 * f1:g} Hz "
                        "(the side-band f2 - 2 f1 must lie above 0 Hz)")
    if problems:
        raise ImdError("; ".join(problems))
    try:
        f0, p, q = common_frequency(f1, f2)
    except drives.DriveError as exc:
        raise ImdError(str(exc)) from None
    if q == 1:
        raise ImdError(f"f2 / f1 = {p} is an integer: the side-bands f2 +- k f1 fall on harmonics of f1 "
                       f"(choose a ratio like {p}.5, f2 = {(p + 0.5) * f1:g} Hz)")
    return TwoTone.from_keys(values)


def imd_from_harmonics(hm: Harmonics, f1: float, f2: float) -> dict[str, Any]:
    """d2, d3, imd, the side-bands and the tones from the harmonics of ``f0`` of one period."""
    f0 = hm.frequency

    def amplitude(f: float) -> float:
        return float(hm.amplitudes[int(round(f / f0)) - 1])

    side = {name: amplitude(f2 + k * f1) for k, name in SIDEBANDS}
    tone = amplitude(f2)
    if not tone > 0:
        raise ImdError("the pressure has no component at f2: the IMD is undefined")
    d2 = (side["f2-f1"] + side["f2+f1"]) / tone
    d3 = (side["f2-2f1"] + side["f2+2f1"]) / tone
    return {"imd": d2 + d3, "d2": d2, "d3": d3, "sidebands_pa": side,
            "tones_pa": {"f1": amplitude(f1), "f2": tone}}


def highest_index(f0: float, f1: float, f2: float) -> int:
    """The harmonic of ``f0`` at the highest side-band ``f2 + 2 f1``."""
    return int(round((f2 + 2 * f1) / f0))


def imd_periodic(params: Parameters, bias: float, amplitude: float, f1: float, f2: float, ratio: float = 4.0,
                 harmonics_count: int | None = None, disc: bool = False) -> ImdPoint:
    """One IMD point by the harmonic-balance periodic steady state over the common period."""
    drive = two_tone_drive(bias, amplitude, f1, f2, ratio)
    form = drive.periodic_form()
    K = highest_index(form.frequency, f1, f2)
    H = int(harmonics_count or math.ceil(SERIES_FACTOR * K))
    if H < K:
        raise ImdError(f"harmonics = {H} violates harmonics >= {K} (the side-band f2 + 2 f1 is harmonic {K} "
                       f"of the common frequency {form.frequency:g} Hz)")
    model = ConeDEA(params)
    sol = periodic_steady_state(model, form.voltage, form.frequency, harmonics_count=H)
    t, p = sol.pressure(samples_per_period=max(512, 8 * K), disc=disc)
    found = imd_from_harmonics(fit_harmonics(t, p, form.frequency, K), f1, f2)
    return ImdPoint(bias, amplitude, f1, f2, ratio, method="periodic", **found,
                    settings={"elements": params.n, "common_frequency_hz": form.frequency, "harmonics": H,
                              "disc_radiation": disc, "relative_residual": sol.relative_residual})


def imd_cosim(params: Parameters, bias: float, amplitude: float, f1: float, f2: float, ratio: float = 4.0,
              disc: bool = False, tol: float = 1e-4, max_periods: int = 2000, rtol: float = 1e-7,
              sample_rate: float = 48000.0, fmu_dir=None, method: str = "esdirk3") -> ImdPoint:
    """One IMD point by the co-simulation of the two-tone driver FMU, the DEA and the radiator, run
    period by period (the common period) until the IMD and ``P(f2)`` stop changing."""
    from conedea.analysis.distortion_cosim import run_to_steady_state
    from conedea.cosim.speaker import speaker_system

    drive = two_tone_drive(bias, amplitude, f1, f2, ratio)
    f0 = drive.periodic_form().frequency
    K = highest_index(f0, f1, f2)
    m = int(round(sample_rate / f0))
    if m < 2 * K + 1:
        raise ImdError(f"a sample rate of {sample_rate:g} Hz gives {m} samples per common period; the side-band "
                       f"f2 + 2 f1 (harmonic {K} of {f0:g} Hz) needs at least {2 * K + 1} (>= {(2 * K + 1) * f0:g} Hz)")
    system = speaker_system(params, drive.name, drive.values(),
                            Options(disc_radiation=disc, rtol=rtol, integrator=method), fmu_dir=fmu_dir)

    def measure(hm: Harmonics) -> tuple[float, ...]:
        found = imd_from_harmonics(hm, f1, f2)
        return found["imd"], found["tones_pa"]["f2"]

    hm, _, periods = run_to_steady_state(system, params, f0, m, K, measure, tol, max_periods)
    return ImdPoint(bias, amplitude, f1, f2, ratio, method="cosim", **imd_from_harmonics(hm, f1, f2),
                    settings={"elements": params.n, "common_frequency_hz": f0, "communication_step_s": 1 / (f0 * m),
                              "periods": periods, "rtol": rtol, "integrator": method, "steady_state_tol": tol,
                              "disc_radiation": disc})

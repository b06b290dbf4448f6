"""THD by the time-domain co-simulation of the driver, DEA and radiator FMUs, run until the periodic
steady state is detected (not for a guessed duration).

The communication step divides the period exactly, ``h = 1 / (f * m)`` with ``m = round(48 kHz / f)``
samples per period (at least 16), so each period's samples give the harmonics of Eq. 20 directly.
Once sound has reached the receptor, every period's THD and fundamental are compared with the
previous period's; the run stops when both change by less than ``tol`` (relative) over three
periods in a row, and reports the last period.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from conedea_plant import ConedeaError, Parameters, drives
from conedea_plant.distortion import Harmonics, harmonics as fit_harmonics
from conedea_plant.options import Options
from conedea_plant.elements import longest_sound_delay, spl_of_amplitude

from conedea.cosim.master import CoSimulation
from conedea.cosim.speaker import speaker_system
from conedea.analysis.distortion import DRIVES, HARMONICS, ThdPoint, check_drive_settings



class SteadyStateNotReached(ConedeaError, RuntimeError):
    """The harmonics kept changing up to the largest number of periods allowed."""


def run_to_steady_state(system, params: Parameters, frequency: float, m: int, count: int,
                        measure: Callable[[Harmonics], tuple[float, ...]], tol: float = 1e-4,
                        max_periods: int = 2000) -> tuple[Harmonics, np.ndarray, int]:
    """Co-simulate ``system`` period by period (``m`` steps of ``1/(frequency m)``) until every
    quantity of ``measure(harmonics)`` changes by less than ``tol`` (relative) from one period to
    the next, three periods in a row, once sound has reached the receptor; returns the last
    period's harmonics ``1..count`` of the pressure, its recorded rows and the periods run."""
    h = 1.0 / (frequency * m)
    delay = longest_sound_delay(params.r_o, params.h_r, params.l_e, params.c0) + 2 * h
    previous = None
    calm = 0
    with CoSimulation(system).session(h, record=[("radiator", "p")]) as run:
        periods = 0
        while True:
            rows = run.advance(m)
            periods += 1
            if run.time - (m * h) < delay:
                continue  # this period still holds the silence before the first sound
            hm = fit_harmonics(rows["time"], rows["radiator.p"], frequency, count)
            now = measure(hm)
            if previous is not None:
                change = max(abs(a - b) / max(abs(a), 1e-12) for a, b in zip(now, previous))
                calm = calm + 1 if change < tol else 0
                if calm >= 3:
                    return hm, rows, periods
            previous = now
            if periods >= max_periods:
                raise SteadyStateNotReached(
                    f"the harmonics still change by {change:.2e} (> {tol:g}) after {periods} periods of {frequency:g} Hz")


def thd_cosim(params: Parameters, bias: float, amplitude: float, frequency: float, drive: str = "sine",
              disc: bool = False, tol: float = 1e-4, max_periods: int = 2000, rtol: float = 1e-7,
              sample_rate: float = 48000.0, waveform: bool = False, fmu_dir=None,
              method: str = "esdirk3", air_loading: bool = False) -> ThdPoint:
    check_drive_settings(bias, amplitude, frequency, drive)
    if drives.DRIVES[drive].fmu_model is None:
        raise ConedeaError(f"the co-simulation needs a driver FMU; the {drive} drive has none "
                           f"(drives with one: {', '.join(d for d in DRIVES if drives.DRIVES[d].fmu_model)})")
    m = int(round(sample_rate / frequency))
    if m < 2 * HARMONICS + 1:
        raise ConedeaError(f"a sample rate of {sample_rate:g} Hz gives {m} samples per period of {frequency:g} Hz; "
                           f"{HARMONICS} harmonics need at least {2 * HARMONICS + 1} (>= {(2 * HARMONICS + 1) * frequency:g} Hz)")
    h = 1.0 / (frequency * m)
    system = speaker_system(params, drive, {"V0": bias, "Va": amplitude, "f": frequency},
                            Options(disc_radiation=disc, rtol=rtol, integrator=method, air_loading=air_loading),
                            fmu_dir=fmu_dir)
    hm, rows, periods = run_to_steady_state(system, params, frequency, m, HARMONICS,
                                            lambda hm: (hm.thd, hm.amplitudes[0]), tol, max_periods)
    return ThdPoint(drive, bias, amplitude, frequency, hm.thd, hm.amplitudes.tolist(),
                    float(spl_of_amplitude(hm.amplitudes[0])), "cosim",
                    {"elements": params.n, "communication_step_s": h, "periods": periods, "rtol": rtol,
                     "integrator": method,
                     "steady_state_tol": tol, "disc_radiation": disc,
                     **({"air_loading": True} if air_loading else {})},
                    {"time_s": (rows["time"] - rows["time"][0]).tolist(), "pressure_pa": rows["radiator.p"].tolist()}
                    if waveform else None)

r"""Harmonic distortion of the on-axis pressure (Sect. 4.3): one point, its causes, and sweeps.

A point is the steady state under a periodic drive at bias ``V0``, amplitude ``Va`` and frequency
``f``: the THD of Eq. 20 (first 10 harmonics, referred to the fundamental), the harmonic amplitudes
``P_1..P_10`` [Pa] and the SPL of the fundamental, ``20 log10(P_1 / sqrt 2 / 20 uPa)``.

Drives: the single-tone drives of the registry (:mod:`conedea_plant.drives`, :data:`DRIVES`):
``sine`` (Eq. 21), ``sqrt`` (Eq. 22) and ``predistorted`` (the quasi-static inverse of
:mod:`conedea_plant.drives.predistorted`), all with the peak voltage ``V0 + Va``.

Distortion by cause: the square-rooted drive feeds the membrane a pure-tone load, so its THD is the
part due to the mechanics; the part due to the quadratic voltage term is the THD of the *linear*
plant (Eq. 18 about the equilibrium at ``sqrt(mean V^2)``) driven by the exact electrostatic load
``(V^2(t)/2) dC/dq`` of the drive, whose harmonics come from ``V^2`` alone:

    q_k = (K - (k w)^2 M + j k w B)^-1 (1/2) dC/dq (V^2)_k,    p_k = P(k w) q_k   (radiator kernel).

Sweeps run the points in parallel processes (or on a Dask cluster), write each point to disk as it
finishes (``points.jsonl`` beside the sweep's settings in ``sweep.json``) and resume from them.
"""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from conedea_plant import ConeDEA, ConedeaError, Parameters
from conedea_plant import drives
from conedea_plant.distortion import Harmonics, harmonics as fit_harmonics
from conedea_plant.linear import linearize
from conedea_plant.options import DEFAULT, OptionError, Options
from conedea_plant.parameters import parameters_from_mapping
from conedea_plant.periodic import periodic_steady_state
from conedea_plant.elements import spl_of_amplitude
from conedea_plant.radiator import pressure_kernel

from conedea.io import ensure_folder, locked, output_error, write_text

HARMONICS = 10


class ThdError(ConedeaError, ValueError):
    """Bad settings of a distortion computation."""


#: the drives whose THD is defined (single periodic tones of the registry, conedea_plant.drives)
DRIVES = drives.names("tone")


def check_drive_settings(bias: float, amplitude: float, frequency: float, drive: str) -> None:
    """The drive's own checks (one set of bounds, :mod:`conedea_plant.drives`) and the THD's: it
    refers to the fundamental, which a drive without bias or amplitude does not have."""
    problems = []
    try:
        cls = drives.drive_class(drive, "tone")
    except drives.DriveError as exc:
        raise ThdError(str(exc)) from None
    problems = cls.problems({"bias": bias, "amplitude": amplitude, "frequency": frequency}, "key")
    for key, x in (("bias", bias), ("amplitude", amplitude)):
        if drives.is_number(x) and x == 0:
            problems.append(f"{key} = {float(x)!r} V violates {key} > 0 (the THD needs a fundamental)")
    if problems:
        raise ThdError("; ".join(problems))


def make_drive(model: ConeDEA, bias: float, amplitude: float, frequency: float, drive: str) -> drives.Drive:
    """The checked drive of a THD point."""
    check_drive_settings(bias, amplitude, frequency, drive)
    return drives.DRIVES[drive].from_keys({"bias": bias, "amplitude": amplitude, "frequency": frequency}, model)


@dataclass(frozen=True)
class ThdPoint:
    drive: str
    bias_V: float
    amplitude_V: float
    frequency_hz: float
    thd: float
    harmonics_pa: list[float]
    spl_db: float
    method: str
    settings: dict[str, Any] = field(default_factory=dict)
    waveform: dict[str, list[float]] | None = None  # one period: time_s, pressure_pa

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def thd_periodic(params: Parameters, bias: float, amplitude: float, frequency: float, drive: str = "sine",
                 harmonics_count: int = 16, disc: bool = False, waveform: bool = False,
                 air_loading: bool = False) -> ThdPoint:
    """One THD point by the harmonic-balance periodic steady state (with the air's radiation
    impedance on every harmonic if ``air_loading``)."""
    model = ConeDEA(params)
    form = make_drive(model, bias, amplitude, frequency, drive).periodic_form()
    sol = periodic_steady_state(model, form.voltage, form.frequency, harmonics_count=harmonics_count,
                                air_loading=air_loading)
    t, p = sol.pressure(disc=disc)
    h = fit_harmonics(t, p, frequency, HARMONICS)
    peak, element, _ = sol.peak_field()
    return ThdPoint(drive, bias, amplitude, frequency, h.thd, h.amplitudes.tolist(),
                    float(spl_of_amplitude(h.amplitudes[0])), "periodic",
                    {"elements": params.n, "harmonics": harmonics_count, "disc_radiation": disc,
                     "air_loading": bool(air_loading), "relative_residual": sol.relative_residual,
                     "peak_field_V_per_m": peak, "peak_field_element": element,
                     "breakdown_margin": params.E_b / peak if params.E_b > 0 and peak > 0 else None},
                    {"time_s": t.tolist(), "pressure_pa": p.tolist()} if waveform else None)


def voltage_part(params: Parameters, bias: float, amplitude: float, frequency: float, drive: str = "sine",
                 disc: bool = False, samples: int = 256) -> Harmonics:
    """Pressure harmonics of the linear plant under the drive's exact electrostatic load: the
    distortion due to the quadratic voltage term alone (phases in the sine basis of
    :class:`~conedea_plant.distortion.Harmonics`)."""
    model = ConeDEA(params)
    volts = make_drive(model, bias, amplitude, frequency, drive).periodic_form().voltage
    t = np.arange(samples) / (samples * frequency)
    v2 = volts(t) ** 2
    lin = linearize(model, math.sqrt(float(np.mean(v2))))
    spectrum = np.fft.rfft(v2) / samples  # V^2 = sum_k Re(2 c_k e^{jkwt})
    dCdq = lin.current_vector()
    K, M, B = (x.toarray() for x in (lin.stiffness, lin.mass, lin.damping))
    p_hat = np.empty(HARMONICS, dtype=complex)
    for k in range(1, HARMONICS + 1):
        w = 2 * np.pi * frequency * k
        q_k = np.linalg.solve(K - w * w * M + 1j * w * B, 0.5 * dCdq * 2 * spectrum[k])
        p_hat[k - 1] = pressure_kernel(model, lin.equilibrium.q, np.array([w]), disc=disc)[0] @ q_k
    # Re(p e^{jkwt}) = |p| sin(kwt + arg p + pi/2)
    return Harmonics(float(frequency), np.abs(p_hat), np.angle(p_hat) + np.pi / 2, 0.0)


def thd_voltage_part(params: Parameters, bias: float, amplitude: float, frequency: float, drive: str = "sine",
                     disc: bool = False) -> float:
    """THD due to the quadratic voltage term (see :func:`voltage_part`)."""
    return voltage_part(params, bias, amplitude, frequency, drive, disc).thd


def thd_linear(params: Parameters, bias: float, amplitude: float, frequency: float, drive: str = "sine",
               disc: bool = False, waveform: bool = False) -> ThdPoint:
    """One THD point of the *linear* dynamics (fidelity option ``dynamics = "linear"``): the plant
    linearised about the drive's rms voltage under the exact load ``(V^2/2) dC/dq``
    (:func:`voltage_part`), so only the quadratic voltage term distorts."""
    h = voltage_part(params, bias, amplitude, frequency, drive, disc)
    wave = None
    if waveform:
        t = np.arange(512) / (512 * frequency)
        k = np.arange(1, HARMONICS + 1)
        p = np.sin(2 * np.pi * frequency * np.outer(t, k) + h.phases) @ h.amplitudes
        wave = {"time_s": t.tolist(), "pressure_pa": p.tolist()}
    return ThdPoint(drive, bias, amplitude, frequency, h.thd, h.amplitudes.tolist(),
                    float(spl_of_amplitude(h.amplitudes[0])), "linear",
                    {"elements": params.n, "dynamics": "linear", "disc_radiation": disc}, wave)


def _periodic(params, bias, amplitude, frequency, drive, options, waveform, fmu_dir):
    return thd_periodic(params, bias, amplitude, frequency, drive, options.harmonics, options.disc_radiation, waveform,
                        air_loading=options.air_loading)


def _linear(params, bias, amplitude, frequency, drive, options, waveform, fmu_dir):
    return thd_linear(params, bias, amplitude, frequency, drive, options.disc_radiation, waveform)


def _cosim(params, bias, amplitude, frequency, drive, options, waveform, fmu_dir):
    from conedea.analysis.distortion_cosim import thd_cosim  # the FMU path: imported only when asked for

    options = options.with_defaults(rtol=1e-7)
    rate = 1.0 / options.step if options.step is not None else 48000.0
    return thd_cosim(params, bias, amplitude, frequency, drive, disc=options.disc_radiation, rtol=options.rtol,
                     sample_rate=rate, waveform=waveform, fmu_dir=fmu_dir, method=options.integrator,
                     air_loading=options.air_loading)


#: (steady_state, dynamics) fidelity options -> how a THD point is computed
THD_PATHS: dict[tuple[str, str], Callable[..., ThdPoint]] = {
    ("periodic", "nonlinear"): _periodic,
    ("periodic", "linear"): _linear,
    ("cosim", "nonlinear"): _cosim,
}


def thd_path(options: Options) -> Callable[..., ThdPoint]:
    """The function of :data:`THD_PATHS` the fidelity ``options`` choose, or one line saying why none."""
    options.require("radiator", ("retarded",), "a THD point (the periodic solver and the radiator FMU)")
    options.require("theta", (0.0,), "a THD point (the pressure on the axis)")
    key = (options.steady_state, options.dynamics)
    if key not in THD_PATHS:
        raise OptionError(f"dynamics = {options.dynamics!r} is not available with steady_state = "
                          f"{options.steady_state!r} (there: " + ", ".join(
                              repr(d) for s, d in THD_PATHS if s == options.steady_state) + ")")
    if options.air_loading and key == ("periodic", "linear"):
        raise OptionError("air_loading = True is available with nonlinear dynamics only (the periodic solver: "
                          "Z(w) on every harmonic; the co-simulation: its added mass); the linear-dynamics THD has none")
    return THD_PATHS[key]


def thd_point(params: Parameters, bias: float, amplitude: float, frequency: float, drive: str = "sine",
              options: Options = DEFAULT, waveform: bool = False, fmu_dir=None) -> ThdPoint:
    """One THD point by the path the fidelity ``options`` choose (:data:`THD_PATHS`): ``steady_state``
    (periodic solver or co-simulation), ``dynamics``, ``disc_radiation``, ``harmonics`` (periodic),
    ``integrator``, ``rtol`` and ``step`` (co-simulation), ``elements``."""
    return thd_path(options)(options.apply(params), bias, amplitude, frequency, drive, options, waveform, fmu_dir)


# ----------------------------------------------------------------------------------------- sweeps
@contextmanager
def process_pool(workers: int | None):
    """Worker processes for independent points, each with a single-threaded BLAS.

    Forked workers inherit the parent's multi-threaded BLAS pool; with two of them on two cores the
    small dense solves of the periodic solver spin against each other (measured: 0.5 s a point
    instead of 0.04 s). Spawned workers with ``OPENBLAS_NUM_THREADS=1`` run at the serial speed.
    """
    saved = {k: os.environ.get(k) for k in _BLAS_THREADS}
    os.environ.update({k: "1" for k in _BLAS_THREADS})
    try:
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count(),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            yield pool
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


_BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: below this many points the start of worker processes (about a second) costs more than it saves
PARALLEL_MIN_POINTS = 40


def _point_task(args: tuple) -> dict[str, Any]:
    """A picklable task for process pools and Dask workers."""
    values, bias, amplitude, frequency, drive, harmonics_count, disc, *rest = args
    waveform = bool(rest[0]) if rest else False
    air = bool(rest[1]) if len(rest) > 1 else False
    try:
        return thd_periodic(parameters_from_mapping(values), bias, amplitude, frequency, drive,
                            harmonics_count, disc, waveform, air_loading=air).as_dict()
    except ConedeaError as exc:
        return {"drive": drive, "frequency_hz": frequency, "amplitude_V": amplitude, "error": str(exc)}


def thd_points(params: Parameters, points: Iterable[tuple[float, float, float, str]], harmonics_count: int = 16,
               disc: bool = False, workers: int | None = None, waveform: bool = False,
               progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """THD points ``(bias, amplitude, frequency, drive)`` in parallel processes, in the given order;
    a failed point is a dict with an ``error`` entry."""
    values = params.as_dict()
    tasks = [(values, b, a, f, d, harmonics_count, disc, waveform) for b, a, f, d in points]
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    done = 0
    if (workers or os.cpu_count() or 1) <= 1 or len(tasks) < (2 if workers else PARALLEL_MIN_POINTS):
        for i, task in enumerate(tasks):
            results[i] = _point_task(task)
            done += 1
            if progress:
                progress(done, len(tasks))
        return results
    with process_pool(workers) as pool:
        futures = {pool.submit(_point_task, t): i for i, t in enumerate(tasks)}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            done += 1
            if progress:
                progress(done, len(tasks))
    return results


def _key(point: dict[str, Any]) -> tuple[str, float]:
    return point["drive"], float(point["frequency_hz"])


def run_sweep(params: Parameters, bias: float, amplitude: float, frequencies: Iterable[float],
              drives_wanted: Iterable[str], out_dir: str | Path, harmonics_count: int = 16, disc: bool = False,
              workers: int | None = None, dask_address: str | None = None,
              progress: Callable[[int, int], None] | None = None, air_loading: bool = False) -> list[dict[str, Any]]:
    """Every (drive, frequency) point, resumed from ``out_dir`` and written there as it finishes
    (with the air's radiation impedance on every harmonic if ``air_loading``)."""
    frequencies = [float(f) for f in frequencies]
    drives_wanted = list(drives_wanted)
    for d in drives_wanted:
        check_drive_settings(bias, amplitude, min(frequencies) if frequencies else 1.0, d)
    out = ensure_folder(out_dir)
    with locked(out, ".sweep.lock", wait=False, what="another thd-sweep"):
        return _sweep_locked(params, bias, amplitude, frequencies, drives_wanted, out, harmonics_count, disc,
                             workers, dask_address, progress, air_loading)


#: the entries every kept sweep point has (a record without them is computed again)
POINT_KEYS = ("drive", "frequency_hz", "thd", "spl_db")


def resume_points(points_file: Path) -> dict[tuple[str, float], dict[str, Any]]:
    """The good points of ``points_file``, which is repaired first: a last line cut short by an
    interruption (no newline at its end) is dropped, so that the next record starts on a line of
    its own. Lines that are not JSON records with :data:`POINT_KEYS` (or not UTF-8) are skipped:
    their points are computed again."""
    done: dict[tuple[str, float], dict[str, Any]] = {}
    if not points_file.exists():
        return done
    try:
        data = points_file.read_bytes()
        if data and not data.endswith(b"\n"):
            with open(points_file, "r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)
            data = data[: data.rfind(b"\n") + 1]
    except OSError as exc:
        raise output_error(points_file, exc, "the sweep's points") from None
    for line in data.splitlines():
        try:
            point = json.loads(line.decode("utf-8"))
            key = _key(point)
        except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError):
            continue
        if "error" not in point and all(k in point for k in POINT_KEYS):
            done[key] = point
    return done


def _sweep_locked(params, bias, amplitude, frequencies, drives_wanted, out, harmonics_count, disc,
                  workers, dask_address, progress, air_loading=False) -> list[dict[str, Any]]:
    settings = {"parameters": params.as_dict(), "bias_V": bias, "amplitude_V": amplitude,
                "harmonics": harmonics_count, "disc_radiation": disc}
    if air_loading:  # only when on: the settings of earlier sweeps (without it) still match
        settings["air_loading"] = True
    settings_file, points_file = out / "sweep.json", out / "points.jsonl"
    if settings_file.exists():
        try:
            previous = json.loads(settings_file.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ThdError(f"{settings_file} is not a sweep's settings ({exc}); choose another --out or remove it") from None
        if previous != settings:
            raise ThdError(f"{out} holds a sweep with other settings; choose another --out or remove it")
    else:
        write_text(settings_file, json.dumps(settings, indent=1))
    done = resume_points(points_file)
    todo = [(d, f) for d in drives_wanted for f in frequencies if (d, f) not in done]
    total = len(drives_wanted) * len(frequencies)
    values = params.as_dict()
    tasks = [(values, bias, amplitude, f, d, harmonics_count, disc, False, air_loading) for d, f in todo]
    try:
        sink = open(points_file, "a", encoding="utf-8")
    except OSError as exc:
        raise output_error(points_file, exc, "the sweep's points") from None
    with sink:
        def keep(point):
            try:
                sink.write(json.dumps(point) + "\n")
                sink.flush()
            except OSError as exc:  # a full disk: a line cut short is repaired on resume
                with contextlib.suppress(OSError):
                    sink.close()  # its buffer cannot be written either: no second error on leaving
                raise output_error(points_file, exc, "the sweep's points") from None
            if "error" not in point:
                done[_key(point)] = point
            if progress:
                progress(len(done), total)

        if progress:
            progress(len(done), total)
        if dask_address:
            try:
                from dask.distributed import Client, as_completed as dask_completed
            except ImportError:
                raise ThdError("--dask needs the 'distributed' package (pip install 'conedea[dask]')") from None
            try:
                client = Client(dask_address, timeout=10)
            except Exception as exc:
                raise ThdError(f"cannot reach the Dask scheduler at {dask_address}: {exc}") from None
            try:
                for future in dask_completed(client.map(_point_task, tasks, pure=False)):
                    keep(future.result())
            finally:
                client.close()
        elif (workers or os.cpu_count() or 1) <= 1 or len(tasks) < (2 if workers else PARALLEL_MIN_POINTS):
            for task in tasks:
                keep(_point_task(task))
        else:
            with process_pool(workers) as pool:
                for future in as_completed([pool.submit(_point_task, t) for t in tasks]):
                    keep(future.result())
    missing = [(d, f) for d in drives_wanted for f in frequencies if (d, f) not in done]
    if missing:
        d, f = missing[0]
        raise ThdError(f"{len(missing)} sweep point(s) failed, e.g. {d} at {f:g} Hz; see {points_file}")
    return [done[(d, f)] for d in drives_wanted for f in frequencies]

"""Commands of the system level: ``simulate`` (a scene) and ``play`` (an audio file through the
co-simulation to the predicted sound pressure)."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from conedea_plant import ConedeaError, ConedeaWarning

from conedea.budget import MAX_STEPS, check_budget
from conedea.cli.common import UsageError, command, finite_float
from conedea.io import check_not_input, check_writable
from conedea.results import TimeSeriesResult

#: the choices of play's flags, spelt out so that ``play --help`` and a bad argument need no NumPy
#: (a test checks them against conedea_plant.drives.MAPPING_NAMES and conedea.report.audio)
DRIVE_MAPPINGS = ("sine", "sqrt")
SAMPLE_FORMATS = ("float", "pcm16")
SCALES = ("peak", "pascal")


def _simulate_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", metavar="SCENE.toml", help="the scene file")
    p.add_argument("--out", default="results/scene", help="folder of the results (default results/scene)")


def _key_numbers(results) -> list[str]:
    """One line per result with its key figures."""
    lines = []
    if "static" in results:
        r = results["static"]
        lines.append(f"static: z_disc = {1e3 * r['z_disc_m']:.4g} mm, C = {1e12 * r['capacitance_F']:.4g} pF "
                     f"at {r['voltage_V']:g} V")
    if "modes" in results:
        f = results["modes"]["frequencies_hz"][:4]
        lines.append("modes: " + ", ".join(f"{x:.1f}" for x in f) + " Hz" + (" ..." if len(results["modes"]["frequencies_hz"]) > 4 else ""))
    if "spl" in results:
        spl = [x for x in results["spl"]["spl_db"] if x is not None and x == x and abs(x) != float("inf")]
        if spl:
            lines.append(f"spl: {min(spl):.1f} to {max(spl):.1f} dB over {results['spl']['frequency_hz'][0]:g}-"
                         f"{results['spl']['frequency_hz'][-1]:g} Hz")
    if "thd" in results:
        lines.append(f"thd: {100 * results['thd']['thd']:.3f} % at {results['thd']['frequency_hz']:g} Hz")
    if "timeseries" in results:
        t = results["timeseries"]
        lines.append(f"time series: {t['rows']} rows every {1e6 * t['step_s']:.4g} us")
    if "pressure" in results:
        p = results["pressure"]
        lines.append(f"pressure: peak {p['peak_pa']:.4g} Pa, {p['samples']} samples in {p['wav']}")
    return lines


def _simulate_text(res) -> str:
    lines = [f"scene {res['scene']} (n = {res['elements']})"]
    for path, results in res["plan"].items():
        lines.append(f"  {path}: {', '.join(results)}")
    lines += ["  " + line for line in _key_numbers(res["results"])]
    lines.append(f"results in {res['out']}/: " + ", ".join(res["files"] + ["scene.json"]))
    return "\n".join(lines)


@command("simulate", "run a scene: the results it names, by the cheapest models that deliver them", _simulate_args, _simulate_text)
def run_simulate(args, params):
    from conedea.report.progress import Progress

    from conedea.scenes import COSIM, load_scene, run_scene

    scene = load_scene(args.scene)
    if args.overrides or args.params or args.elements:
        raise ConedeaError("a scene names its speaker in [speaker]; --params, --set and --elements do not apply")
    if args.plot and COSIM not in scene.plan():
        raise UsageError("--plot draws the scene's time series, and this scene names none "
                         "(disc_motion, node_motion, current, pressure); its other figures go to --out")
    series: dict = {}
    with Progress("simulate", 1.0) as bar:
        summary = run_scene(scene, args.out, progress=lambda what, frac: bar.update(frac), series=series)
    summary["out"] = str(Path(args.out))
    return TimeSeriesResult(summary, series, f"scene {Path(args.scene).name}: {scene.driver['kind']} drive, "
                                             f"n = {scene.params.n}")


def _play_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", metavar="IN.wav", help="the audio to play (any common sample rate, mono or stereo)")
    p.add_argument("output", metavar="OUT.wav", help="the predicted on-axis sound pressure, at the input's rate")
    p.add_argument("--bias", type=finite_float, default=1500.0, help="bias V0 [V] (default 1500)")
    p.add_argument("--amplitude", type=finite_float, default=600.0, help="amplitude Va [V] at full scale (default 600)")
    p.add_argument("--drive", choices=DRIVE_MAPPINGS, default="sqrt",
                   help="mapping of the signal onto the voltage: V0 + Va s (sine) or sqrt(V0^2 + Va^2 + 2 V0 Va s)")
    p.add_argument("--format", choices=SAMPLE_FORMATS, default="float", dest="sample_format",
                   help="sample format of OUT.wav: 32-bit float or 16-bit PCM")
    p.add_argument("--scale", choices=SCALES, default="peak",
                   help="peak: the peak is full scale, as every player plays it (the pascal per full scale goes "
                        "into the WAV's metadata and the result); pascal: float samples in Pa, which players clip "
                        "beyond +-1 Pa (a warning says so)")
    p.add_argument("--normalise", action="store_true", help="the same as --format pcm16 --scale peak")
    p.add_argument("--separate", action="store_true",
                   help="the design's shape: driver FMU -> DEA FMU -> radiator FMU (the same as --fmus separate; "
                        "default: the fused speaker FMU, the same pressure in about half the time)")


def _play_text(res) -> str:
    scale = (f"full scale = {res['pascal_per_full_scale']:.6g} Pa" if res["pascal_per_full_scale"]
             else "float samples in Pa")
    level = (f"SPL {res['spl_db']:.1f} dB over the file" if res["spl_db"] is not None
             else "silent (the pressure is zero throughout)")
    return (f"{res['output']}: {res['samples']} samples at {res['sample_rate_hz']} Hz ({res['duration_s']:.3f} s), "
            f"{res['format']}, peak {res['peak_pa']:.4g} Pa, {scale}; {level}\n"
            f"{res['fmus']} FMUs: real-time factor {res['real_time_factor']:.3g} "
            f"({res['stepping_s']:.3g} s of stepping for {res['duration_s']:.3g} s of audio)")


@command("play", "play a WAV file through the co-simulated speaker into a WAV of the predicted pressure",
         _play_args, _play_text, options={"disc_radiation": None, "air_loading": None, "theta": None,
                                          "integrator": None, "rtol": 1e-5, "h_max": None,
                                          "fmus": "fused"})
def run_play(args, params):
    import numpy as np

    from conedea_plant.drives import Wav
    from conedea_plant.elements import spl_of_rms

    from conedea.report.audio import PressureWavWriter, input_wav_warnings
    from conedea.report.envelope import Envelope
    from conedea.report.progress import Progress

    from conedea.cosim.master import CoSimulation
    from conedea.cosim.speaker import speaker_system

    check_not_input(args.output, args.input)
    options = args.options
    if args.separate:
        if getattr(args, "option_fmus", None) not in (None, "separate"):
            raise UsageError(f"--separate contradicts --fmus {args.option_fmus}")
        options = options.replace(fmus="separate")
    # the drive (its settings and the file; the driver FMU reads it again) and the output place,
    # checked before the co-simulation (which is not to be thrown away)
    drive = Wav.from_keys({"bias": args.bias, "amplitude": args.amplitude, "mapping": args.drive,
                           "file": str(Path(args.input).resolve())})
    rate, samples = drive.signal.sample_rate, drive.signal.size
    if 1.0 / rate >= params.h_r / params.c0:  # no pressure can arrive within a step: every step is refused
        raise UsageError(f"the input's sample rate {rate:g} Hz is too low: a step of 1/rate = {1.0 / rate:.4g} s exceeds "
                         f"the sound's delay h_r/c0 = {params.h_r / params.c0:.4g} s to the receptor (the rate must "
                         f"exceed c0/h_r = {params.c0 / params.h_r:.4g} Hz; resample the input)")
    name, values = drive.name, drive.values()
    del drive  # its samples: the driver FMU holds its own copy, this one would only add to the memory
    for problem in input_wav_warnings(args.input):
        warnings.warn(ConedeaWarning(problem), stacklevel=2)
    check_writable(args.output)
    check_budget("play: samples", samples, MAX_STEPS)
    sample_format, scale = ("pcm16", "peak") if args.normalise else (args.sample_format, args.scale)
    # the fused speaker FMU: the same pressure as the separate DEA and radiator, twice as fast
    system = speaker_system(params, name, values, options)
    recorded = ("speaker" if options.fmus == "fused" else "radiator", "p")
    record = [recorded, ("driver", "V")] if args.plot else [recorded]
    writer = PressureWavWriter(args.output, rate, sample_format, scale)
    energy = [0.0]
    shown = Envelope(["time", ".".join(recorded), "driver.V"], samples) if args.plot else None  # min-max bands

    def sink(rows):
        p = rows[:, 1][: max(samples - writer.frames, 0)]
        energy[0] += float(np.dot(p, p))
        writer.write(p)
        if shown is not None:
            shown.add(rows)

    sim = CoSimulation(system)
    try:
        with Progress("play", 1.0) as bar:
            sim.run((samples - 1) / rate, 1.0 / rate, record=record, progress=bar.fraction, keep=False,
                    sinks=[sink])
    except (ConedeaError, KeyboardInterrupt) as exc:
        _keep_partial(writer, exc)
        raise
    written = writer.close()
    rms = float(np.sqrt(energy[0] / max(written.samples, 1)))
    summary = {"output": str(written.path), "samples": written.samples, "sample_rate_hz": written.sample_rate,
               "duration_s": samples / rate, "peak_pa": written.peak_pa, "format": sample_format, "scale": scale,
               "pascal_per_full_scale": written.pascal_per_full_scale,
               "spl_db": float(spl_of_rms(rms)) if rms > 0 else None, "drive": args.drive, "bias_V": args.bias,
               "amplitude_V": args.amplitude, "elements": params.n, "fmus": options.fmus,
               # stepping wall time (the communication steps, not the start-up) over the audio's duration
               "stepping_s": sim.stepping_seconds, "real_time_factor": sim.stepping_seconds / (samples / rate),
               "stepping_cpu_s": sim.stepping_cpu_seconds}  # the CPU time in them (the load does not add to it)
    series = shown.series() if shown is not None and shown.rows else None
    return TimeSeriesResult(summary, series, f"play {Path(args.input).name}: {args.drive} drive, V0 = {args.bias:g} V, "
                                             f"Va = {args.amplitude:g} V, n = {params.n}")


def _keep_partial(writer, exc: BaseException) -> None:
    """After a failure or SIGINT: the samples computed so far into the WAV, said on one line."""
    if writer.frames <= (0 if isinstance(exc, KeyboardInterrupt) else 1):  # a failure at t0: nothing to keep
        writer.discard()
        return
    try:
        written = writer.close()
    except ConedeaError as err:
        print(f"conedea: warning: the samples computed so far could not be kept: {err}", file=sys.stderr)
        return
    why = "interrupted" if isinstance(exc, KeyboardInterrupt) else "the run failed"
    print(f"conedea: warning: {why}: the {written.samples} samples computed so far "
          f"({written.samples / written.sample_rate:.3f} s) are in {written.path}", file=sys.stderr)


def _build_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="build/fmu", help="output folder (default build/fmu)")


@command("build-fmus", "build the driver, DEA and radiator FMUs for the speaker's number of elements",
         _build_args, lambda res: "\n".join(res["fmus"]), plots=False)
def run_build(args, params):
    import subprocess

    from conedea.io import ensure_folder

    ensure_folder(args.out)  # an unwritable --out is one line here, not the builder's traceback
    run = subprocess.run([sys.executable, "-m", "conedea.cosim.package", "--elements", str(params.n), "--out", args.out],
                         capture_output=True, text=True)
    if run.returncode != 0:
        raise ConedeaError(f"building the FMUs failed: {run.stderr.strip()[-500:]}")
    return {"fmus": run.stdout.split(), "elements": params.n}

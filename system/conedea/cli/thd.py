"""Commands on distortion: ``thd`` (one point), ``thd-sweep`` (Fig. 7) and ``imd`` (two tones)."""

from __future__ import annotations

import argparse
from pathlib import Path


from conedea.results import ThdResult, ThdSweepResult
from conedea.cli.common import UsageError, command, finite_float, frequency_hz, point_count, positive_int, worker_count


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bias", type=finite_float, default=1500.0, help="bias V0 [V] (default 1500)")
    p.add_argument("--amplitude", type=finite_float, default=600.0, help="amplitude Va [V] (default 600)")


#: the tone drives (``conedea_plant.drives.names("tone")``), spelt out so that ``thd --help`` and a
#: bad argument need no NumPy (tests/test_cli_index.py checks them)
TONE_DRIVES = ("sine", "sqrt", "predistorted")


def _thd_args(p: argparse.ArgumentParser) -> None:
    _common(p)
    p.add_argument("--frequency", type=frequency_hz, default=400.0, help="drive frequency f [Hz] (default 400)")
    p.add_argument("--drive", choices=TONE_DRIVES, default="sine", help="voltage waveform (default sine)")
    p.add_argument("--causes", action="store_true",
                   help="also split the THD into the quadratic-voltage and the mechanical part")


def _thd_text(res) -> str:
    lines = [f"{res['drive']} drive, V0 = {res['bias_V']:g} V, Va = {res['amplitude_V']:g} V, f = {res['frequency_hz']:g} Hz "
             f"({res['method']}, n = {res['settings']['elements']})",
             f"THD = {100 * res['thd']:.3f} %   SPL of the fundamental = {res['spl_db']:.2f} dB",
             "harmonic  P_k [mPa]", *(f"{k + 1:8d}  {p * 1e3:10.5f}" for k, p in enumerate(res["harmonics_pa"]))]
    if "causes" in res:
        c = res["causes"]
        lines.append(f"THD due to the quadratic voltage term (linear mechanics): {100 * c['voltage']:.3f} %")
        lines.append(f"THD due to the mechanics alone (the square-rooted drive at the same V0 and Va, whose V^2 "
                     f"is a pure tone): {100 * c['mechanics']:.3f} %")
    return "\n".join(lines)


def _warn_if_unresolved(params, bias: float, frequency_hz: float) -> None:
    """The unresolved-frequency warning of spl and bode, for the fundamental of a THD point."""
    from conedea_plant import ConeDEA

    from conedea.analysis.linear import LinearPlant

    try:
        plant = LinearPlant.at_bias(ConeDEA(params), bias)
    except Exception:  # no equilibrium at the bias: the THD computation says so on one line
        return
    plant.warn_if_unresolved([frequency_hz])


@command("thd", "total harmonic distortion of the pressure at one drive point (Eq. 20)", _thd_args, _thd_text,
         options=("disc_radiation", "air_loading", "dynamics", "integrator", "rtol", "step", "harmonics",
                  "steady_state"),
         aliases={"steady_state": ("--method",)})
def run_thd(args, params):
    from conedea.report import plots_thd
    from conedea.analysis.distortion import thd_periodic, thd_point, thd_voltage_part

    _warn_if_unresolved(params, args.bias, args.frequency)
    opts = args.options
    point = thd_point(params, args.bias, args.amplitude, args.frequency, args.drive, opts, waveform=bool(args.plot))
    record = point.as_dict()
    waveform = record.pop("waveform", None)
    causes = None
    if args.causes:
        disc = opts.disc_radiation
        mech = point if args.drive == "sqrt" else thd_periodic(params, args.bias, args.amplitude, args.frequency,
                                                               "sqrt", opts.harmonics, disc)
        causes = {"voltage": thd_voltage_part(params, args.bias, args.amplitude, args.frequency, args.drive, disc),
                  "mechanics": mech.thd}
    return ThdResult(record, causes, waveform, f"{args.drive} drive, V0 = {args.bias:g} V, Va = {args.amplitude:g} V, "
                                               f"f = {args.frequency:g} Hz, n = {params.n} ({point.method})")


def _sweep_args(p: argparse.ArgumentParser) -> None:
    _common(p)
    p.add_argument("--fmin", type=frequency_hz, default=100.0, help="lowest frequency [Hz]")
    p.add_argument("--fmax", type=frequency_hz, default=3000.0, help="highest frequency [Hz]")
    p.add_argument("--points", type=point_count, default=60, help="frequencies, log-spaced (default 60)")
    p.add_argument("--drives", default="sine,sqrt", help="comma-separated drives (default sine,sqrt)")
    p.add_argument("--out", default="results/thd-sweep", help="folder of the resumable per-point results")
    p.add_argument("--workers", type=worker_count, default=None, help="parallel processes (default: every core)")
    p.add_argument("--dask", metavar="tcp://HOST:PORT", default=None, help="run the points on a Dask cluster")


def _sweep_text(res) -> str:
    lines = [f"{'f [Hz]':>9}" + "".join(f"  {d + ' SPL':>11} {d + ' THD %':>11}" for d in res["curves"])]
    for i, f in enumerate(res["frequency_hz"]):
        lines.append(f"{f:9.1f}" + "".join(f"  {c['spl_db'][i]:11.2f} {100 * c['thd'][i]:11.3f}"
                                         for c in res["curves"].values()))
    lines.append(f"points kept in {res['out']}")
    return "\n".join(lines)


@command("thd-sweep", "SPL and THD against frequency for several drives (Fig. 7), resumable and parallel",
         _sweep_args, _sweep_text, options=("disc_radiation", "air_loading", "harmonics"))
def run_thd_sweep(args, params):
    import numpy as np

    from conedea.report import plots_thd
    from conedea.report.progress import Progress
    from conedea.analysis.distortion import DRIVES, run_sweep
    from conedea.io import ensure_folder

    if not 0 < args.fmin <= args.fmax:
        raise UsageError(f"need 0 < --fmin <= --fmax (got {args.fmin:g} and {args.fmax:g} Hz)")
    drive_names = [d.strip() for d in args.drives.split(",") if d.strip()]
    unknown = [d for d in drive_names if d not in DRIVES]
    if unknown or not drive_names:
        raise UsageError(f"--drives: unknown drive(s) {', '.join(unknown) or '(none given)'} (choose from {', '.join(DRIVES)})")
    twice = sorted({d for d in drive_names if drive_names.count(d) > 1})
    if twice:  # each point would be computed and recorded once per mention
        raise UsageError(f"--drives: {', '.join(twice)} given twice (each drive once, e.g. sine,sqrt)")
    ensure_folder(args.out)  # before any work (the modes of the warning below already take a while)
    freqs = np.geomspace(args.fmin, args.fmax, args.points) if args.points > 1 else np.array([args.fmin])
    _warn_if_unresolved(params, args.bias, float(np.max(freqs)))
    with Progress("thd-sweep", len(freqs) * len(drive_names)) as bar:
        points = run_sweep(params, args.bias, args.amplitude, freqs, drive_names, args.out, args.options.harmonics,
                           args.options.disc_radiation, args.workers, args.dask,
                           progress=lambda done, total: bar.update(done), air_loading=args.options.air_loading)
    curves = {d: {"thd": [p["thd"] for p in points if p["drive"] == d],
                  "spl_db": [p["spl_db"] for p in points if p["drive"] == d]} for d in drive_names}
    modes_hz = None
    if args.plot:  # the eigenfrequencies at the bias explain a THD above 100 % in the figure
        from conedea_plant import ConeDEA
        from conedea_plant.linear import linearize, modes

        modes_hz = modes(linearize(ConeDEA(params), args.bias)).frequencies_hz
    return ThdSweepResult(freqs, curves, args.bias, args.amplitude, params.n, str(Path(args.out)), modes_hz,
                          f"V0 = {args.bias:g} V, Va = {args.amplitude:g} V, n = {params.n} (Fig. 7)")


def _imd_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bias", type=finite_float, default=1500.0, help="bias V0 [V] (default 1500)")
    p.add_argument("--amplitude", type=finite_float, default=600.0,
                   help="amplitude Va = Va1 + Va2 [V], the peak excursion from the bias (default 600)")
    p.add_argument("--f1", type=frequency_hz, default=250.0, help="low tone f1 [Hz], amplitude Va1 (default 250)")
    p.add_argument("--f2", type=frequency_hz, default=2125.0, help="high tone f2 [Hz], amplitude Va2 (default 2125)")
    p.add_argument("--ratio", type=finite_float, default=4.0, help="amplitude ratio Va1 / Va2 (default 4, IEC 60268-5)")
    p.add_argument("--method", choices=["periodic", "cosim"], default="periodic",
                   help="periodic steady state by harmonic balance over the common period (default) or the FMU co-simulation")
    p.add_argument("--harmonics", type=positive_int, default=None,
                   help="harmonics of the common frequency in the periodic solver's series (default 1.6 x that of f2 + 2 f1)")
    p.add_argument("--disc", action="store_true", help="include the disc's radiation (off by default, as Eq. 11)")


def _imd_text(res) -> str:
    s = res["settings"]
    lines = [f"two tones, V0 = {res['bias_V']:g} V, Va = {res['amplitude_V']:g} V, f1 = {res['f1_hz']:g} Hz, "
             f"f2 = {res['f2_hz']:g} Hz, Va1 : Va2 = {res['ratio']:g} : 1 ({res['method']}, n = {s['elements']}, "
             f"common period 1/{s['common_frequency_hz']:g} Hz)",
             f"IMD = d2 + d3 = {100 * res['imd']:.3f} %   (d2 = {100 * res['d2']:.3f} %, d3 = {100 * res['d3']:.3f} %)",
             "component  P [mPa]",
             *(f"{name:>9}  {p * 1e3:10.5f}" for name, p in {**res["tones_pa"], **res["sidebands_pa"]}.items())]
    return "\n".join(lines)


@command("imd", "modulation distortion of the f2 tone by f1 under a two-tone drive (IEC 60268-5)", _imd_args, _imd_text)
def run_imd(args, params):
    from conedea.analysis.intermodulation import imd_cosim, imd_periodic
    from conedea.report import plots_thd

    if args.method == "cosim":
        point = imd_cosim(params, args.bias, args.amplitude, args.f1, args.f2, args.ratio, disc=args.disc)
    else:
        point = imd_periodic(params, args.bias, args.amplitude, args.f1, args.f2, args.ratio,
                             harmonics_count=args.harmonics, disc=args.disc)
    res = point.as_dict()
    if args.plot:
        from conedea.report.plots import save

        save(plots_thd.imd_spectrum(res, f"two tones, V0 = {args.bias:g} V, Va = {args.amplitude:g} V, "
                                         f"f1 = {args.f1:g} Hz, f2 = {args.f2:g} Hz, ratio {args.ratio:g}:1 ({args.method})"),
             args.plot)
    return res

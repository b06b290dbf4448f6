"""Commands of the linear analysis at a bias: ``spl`` (Fig. 4a-b) and ``bode`` (Sect. 4.2).

Frequencies are given either as a log-spaced grid (``--fmin``, ``--fmax``, ``--points``, defaults
20 Hz, 3 kHz, 400) or as a list (``--freqs 100,400,2000``), not both. The disc's own radiation is
off unless ``--disc`` (Eq. 11 sums over the membrane only); every result says which.
"""

from __future__ import annotations

import argparse


from conedea.results import BodeResult, SplResult
from conedea.cli.common import UsageError, command, finite_float, frequency_hz, point_count

#: the choices of --method and --output: the keys of conedea.analysis.linear's SOLVERS and BODE_OUTPUTS,
#: named here so that help and a bad argument need not import the linear analysis (a test checks them)
SOLVER_NAMES = ("dense", "banded", "modal")
BODE_OUTPUT_NAMES = ("disc", "pressure", "current")

GRID_DEFAULTS = {"fmin": 20.0, "fmax": 3000.0, "points": 400}


def _frequency_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fmin", type=frequency_hz, help=f"lowest frequency [Hz] (default {GRID_DEFAULTS['fmin']:g})")
    p.add_argument("--fmax", type=frequency_hz, help=f"highest frequency [Hz] (default {GRID_DEFAULTS['fmax']:g})")
    p.add_argument("--points", type=point_count, help=f"number of log-spaced frequencies (default {GRID_DEFAULTS['points']})")
    p.add_argument("--freqs", metavar="F1,F2,...", help="explicit frequencies [Hz] instead of a grid")


def _frequencies(args):
    """The frequencies [Hz] the arguments name (an array)."""
    from conedea.analysis.linear import frequency_grid, parse_frequencies

    grid = {k: getattr(args, k) for k in GRID_DEFAULTS}
    if args.freqs is not None:
        given = [f"--{k}" for k, v in grid.items() if v is not None]
        if given:
            raise UsageError(f"--freqs cannot be combined with {', '.join(given)}")
        return parse_frequencies(args.freqs)
    grid = {k: GRID_DEFAULTS[k] if v is None else v for k, v in grid.items()}
    return frequency_grid(grid["fmin"], grid["fmax"], grid["points"])


def _spl_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bias", type=finite_float, action="append",
                   help="bias voltage V0 [V] (repeatable for Fig. 4b; default 1500)")
    p.add_argument("--amplitude", type=finite_float, action="append",
                   help="voltage amplitude Va [V] of V0 + Va sin(2 pi f t) (repeatable; default 200)")
    _frequency_args(p)


def _spl_text(res) -> str:
    curves = res.get("curves") or [res]
    lines = [f"disc radiation: {'on' if res['disc_radiation'] else 'off'}, "
             f"air loading: {'on' if res.get('air_loading') else 'off'}"]
    for c in curves:
        lines.append(f"V0 = {c['bias_V']:g} V, Va = {c['amplitude_V']:g} V")
        lines.append("  f [Hz]     SPL [dB]  pumping [dB]")
        lines += [f"  {f:9.2f}  {s:8.2f}  {sp:8.2f}"
                  for f, s, sp in zip(res["frequency_hz"], c["spl_db"], c["spl_pumping_db"])]
    return "\n".join(lines)


#: the fidelity options of the linear analysis (``--method`` is the solver's older name)
LINEAR_OPTIONS = {"options": ("radiator", "disc_radiation", "air_loading", "solver"), "aliases": {"solver": ("--method",)}}


@command("spl", "SPL at the on-axis receptor against frequency, linear analysis (Fig. 4a-b)", _spl_args, _spl_text,
         **LINEAR_OPTIONS)
def run_spl(args, params):
    import numpy as np

    from conedea_plant import ConeDEA
    from conedea.report import plots_linear
    from conedea.analysis.linear import LinearPlant, pressure_arguments

    freqs = _frequencies(args)
    biases = args.bias or [1500.0]
    amplitudes = args.amplitude or [200.0]
    model = ConeDEA(params)
    curves, plants = [], {}
    for V0 in biases:
        plants[V0] = plant = plants.get(V0) or LinearPlant.at_bias(model, V0, air_loading=args.options.air_loading)
        for Va in amplitudes:
            curves.append(plant.spl_curve(freqs, Va, **pressure_arguments(args.options)))
    disc_on = args.options.disc_radiation
    meta = {"disc_radiation": disc_on, "air_loading": args.options.air_loading,
            "receptor_distance_m": params.h_r, "elements": params.n, "radiator": args.options.radiator,
            "R_sq_ohm": params.R_sq, "R_s_ohm": params.R_s}
    disc = "with" if disc_on else "without"
    disc += (f" disc, R_sq = {params.R_sq:g} ohm/sq, R_s = {params.R_s:g} ohm"
             if params.R_sq > 0 or params.R_s > 0 else " disc")  # the electrodes' RC line
    rows = [{"bias_V": c.bias_voltage, "amplitude_V": c.amplitude, "spl_db": c.spl_db,
             "spl_pumping_db": c.spl_pumping_db, "pumping_mode_hz": c.pumping_mode_hz} for c in curves]
    if len(rows) == 1:
        c = curves[0]
        md = plants[biases[0]].modes_below(float(np.max(freqs))) if args.plot else None
        return SplResult(freqs, rows, meta, (md.frequencies_hz, md.kinds) if md else ((), ()),
                         f"SPL at {params.h_r:g} m, V0 = {c.bias_voltage:g} V, Va = {c.amplitude:g} V, "
                         f"n = {params.n}, {disc} (Fig. 4a)")
    return SplResult(freqs, rows, meta, title=f"SPL at {params.h_r:g} m, n = {params.n}, {disc} (Fig. 4b)")


WHAT = {"disc": "disc displacement", "pressure": "on-axis pressure", "current": "electrical admittance (current)"}


def _bode_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bias", type=finite_float, default=1500.0, help="bias voltage V0 [V] (default 1500)")
    p.add_argument("--output", choices=list(BODE_OUTPUT_NAMES), default="disc",
                   help="disc displacement, pressure at the receptor, or current (admittance)")
    _frequency_args(p)


def _bode_text(res) -> str:
    lines = [f"{res['output']} / dV at V0 = {res['bias_V']:g} V [{res['unit']}]"
             + (f", phase relative to the delay {res['phase_delay_removed_s'] * 1e3:.4g} ms"
                if res["phase_delay_removed_s"] else "")
             + (f", disc radiation {'on' if res['disc_radiation'] else 'off'}" if res["output"] == "pressure" else ""),
             "  f [Hz]     |H|           phase [deg]"]
    lines += [f"  {f:9.2f}  {m:12.5e}  {ph:9.2f}"
              for f, m, ph in zip(res["frequency_hz"], res["magnitude"], res["phase_deg"])]
    return "\n".join(lines)


@command("bode", "Bode plot of voltage to disc displacement, pressure or current at a bias (Sect. 4.2)",
         _bode_args, _bode_text, **LINEAR_OPTIONS)
def run_bode(args, params):
    import numpy as np

    from conedea_plant import ConeDEA
    from conedea.report import plots_linear
    from conedea.analysis.linear import LinearPlant, bode_data, pressure_arguments

    freqs = _frequencies(args)
    plant = LinearPlant.at_bias(ConeDEA(params), args.bias, air_loading=args.options.air_loading)
    kwargs = pressure_arguments(args.options) if args.output == "pressure" else {
        "disc": args.options.disc_radiation, "method": args.options.solver}
    bd = bode_data(plant, args.output, freqs, **kwargs)
    md = plant.modes_below(float(np.max(freqs))) if args.plot else None
    note = ", phase relative to h_r/c0" if bd.delay_removed else ""
    result = BodeResult(args.output, bd.signal, bd.unit, args.bias, freqs, bd.magnitude, bd.phase_deg,
                        bd.delay_removed, bd.disc_radiation, args.options.air_loading, params.n,
                        (md.frequencies_hz, md.kinds) if md else ((), ()),
                        f"{WHAT[args.output]} / dV, V0 = {args.bias:g} V, n = {params.n}{note}")
    if args.output == "current":
        # the mean power drawn by a drive dV = Va sin(w t) is Va^2 Re(Y) / 2; |Z| = 1/|Y|
        result["power_W_per_V2"] = 0.5 * bd.response.real
        result["impedance_ohm"] = 1.0 / bd.magnitude
        line = plant.electrode_line
        if line is not None:  # the electrodes' RC line (R_sq, R_s > 0)
            result["slowest_time_constant_s"] = float(line.time_constants()[0])
            result["charging_time_99_s"] = line.charging_time(0.99)
    return result

"""Commands of the radiated field off the axis: ``directivity`` (issue 15, item 3)."""

from __future__ import annotations

import argparse


from conedea.cli.common import command, finite_float, frequency_hz

DEFAULT_ANGLES = "0,15,30,45,60,75,90"
DEFAULT_FREQUENCIES = (400.0, 1000.0, 3000.0)


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bias", type=finite_float, default=1500.0, help="bias voltage V0 [V] (default 1500)")
    p.add_argument("--amplitude", type=finite_float, default=200.0,
                   help="voltage amplitude Va [V] of V0 + Va sin(2 pi f t) (default 200)")
    p.add_argument("--frequency", type=frequency_hz, action="append",
                   help="frequency [Hz] (repeatable; default 400, 1000, 3000)")
    p.add_argument("--angles", default=DEFAULT_ANGLES, metavar="A1,A2,...",
                   help=f"angles from the axis [deg], 0..90 (default {DEFAULT_ANGLES})")


def _text(res) -> str:
    lines = [f"SPL [dB] at {res['distance_m']:g} m, V0 = {res['bias_V']:g} V, Va = {res['amplitude_V']:g} V, "
             f"disc radiation {'on' if res['disc_radiation'] else 'off'}, air loading {'on' if res['air_loading'] else 'off'}",
             "  f [Hz]   " + "".join(f"{a:8.1f}" for a in res["angles_deg"]) + "    DI [dB]"]
    for f, row, di in zip(res["frequencies_hz"], res["spl_db"], res["directivity_index_db"]):
        lines.append(f"  {f:8.1f} " + "".join(f"{s:8.2f}" for s in row) + f"   {di:7.2f}")
    return "\n".join(lines)


@command("directivity", "SPL against the angle from the axis at h_r, and the directivity index (linear analysis)",
         _args, _text, options=("disc_radiation", "air_loading"))
def run_directivity(args, params):
    import numpy as np

    from conedea_plant import ConeDEA
    from conedea.analysis.directivity import directivity, parse_angles
    from conedea.analysis.linear import LinearPlant

    freqs = np.array(args.frequency or DEFAULT_FREQUENCIES, dtype=float)
    angles = parse_angles(args.angles)
    plant = LinearPlant.at_bias(ConeDEA(params), args.bias, air_loading=args.options.air_loading)
    res = directivity(plant, freqs, angles, args.amplitude, disc=args.options.disc_radiation)
    if args.plot:
        from conedea.report import plots_directivity

        plots_directivity.polar(args.plot, res)
    return {**res.to_dict(), "elements": params.n}

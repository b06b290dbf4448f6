"""Commands on the plant alone: ``static``, ``force-displacement``, ``modes`` (Sect. 4.1-4.2)."""

from __future__ import annotations

import argparse


from conedea.results import ForceDisplacementResult, LimitsResult, ModesResult, StaticResult
from conedea.cli.common import UsageError, command, finite_float, frequency_hz, point_count, positive_int


def _static_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--voltage", type=finite_float, default=0.0, help="voltage V [V] (default 0)")
    p.add_argument("--force", type=finite_float, default=0.0, help="external axial force on the disc F [N], +z away from the listener")


def _static_text(res) -> str:
    lines = [f"disc position z_n = {res['z_disc_m'] * 1e3:.6g} mm, capacitance C = {res['capacitance_F'] * 1e12:.6g} pF",
             "edge   r [mm]      z [mm]", *(f"{j:4d}  {r * 1e3:9.5f}  {z * 1e3:9.5f}" for j, (r, z) in enumerate(zip(res["r_m"], res["z_m"]))),
             "element  lambda1   lambda2", *(f"{k + 1:7d}  {a:8.5f}  {b:8.5f}" for k, (a, b) in enumerate(zip(res["lambda1"], res["lambda2"])))]
    return "\n".join(lines)


@command("static", "static equilibrium at a voltage and disc force (Fig. 2a)", _static_args, _static_text)
def run_static(args, params):
    from conedea_plant import ConeDEA
    from conedea_plant.statics import equilibrium
    from conedea.report import plots

    model = ConeDEA(params)
    eq0 = equilibrium(model, 0.0, args.force)
    eq = equilibrium(model, args.voltage, args.force, start=eq0)
    r, z = eq.nodes
    lam1, lam2 = eq.stretches
    shown = {"0 V": eq0.nodes} if args.voltage != 0.0 else {}
    shown[f"{args.voltage:g} V"] = (r, z)
    return StaticResult(eq.z_disc, r, z, lam1, lam2, eq.capacitance, shown, (params.r_i, params.r_o),
                        f"Equilibrium profiles, n = {params.n}, F = {args.force:g} N (Fig. 2a)")


def _fd_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--voltage", type=finite_float, action="append", help="voltage V [V] (repeatable; default 0)")
    p.add_argument("--z-min", type=finite_float, default=0.005, help="smallest disc position [m]")
    p.add_argument("--z-max", type=finite_float, default=0.02, help="largest disc position [m]")
    p.add_argument("--points", type=point_count, default=21, help="number of disc positions")


def _fd_text(res) -> str:
    curves = res.get("curves") or [res]
    lines = []
    for c in curves:
        lines.append(f"V = {c['voltage_V']:g} V\n  z_n [mm]   F [N]")
        lines += [f"  {z * 1e3:8.4f}  {f:9.5f}" for z, f in zip(c["z_disc_m"], c["force_N"])]
    return "\n".join(lines)


@command("force-displacement", "force on the disc against its position at fixed voltage (Fig. 2b)", _fd_args, _fd_text)
def run_force_displacement(args, params):
    import numpy as np

    from conedea_plant import ConeDEA
    from conedea_plant.statics import equilibrium, force_displacement
    from conedea.report import plots

    if not args.z_min < args.z_max and args.points > 1:
        raise UsageError(f"--z-min ({args.z_min}) must be smaller than --z-max ({args.z_max})")
    voltages = args.voltage or [0.0]
    model = ConeDEA(params)
    z = np.linspace(args.z_min, args.z_max, args.points) if args.points > 1 else np.array([args.z_min])
    curves = []
    eq0 = equilibrium(model, 0.0)
    for V in voltages:
        eq = equilibrium(model, V, start=eq0)
        curves.append({"voltage_V": V, "z_disc_m": z, "force_N": force_displacement(model, V, z, start=eq),
                       "z_equilibrium_m": eq.z_disc})
    return ForceDisplacementResult(curves)


#: modes reported when neither --count nor --fmax is given
DEFAULT_MODE_COUNT = 20


def _order(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"circumferential order {value} must be >= 0")
    return value


def _modes_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bias", type=finite_float, default=1500.0, help="bias voltage V0 [V] (default 1500, as spl, bode and thd)")
    p.add_argument("--fmax", type=frequency_hz, default=None, help="report every mode below this frequency [Hz]")
    p.add_argument("--count", type=positive_int, default=None,
                   help=f"report the lowest COUNT modes (default {DEFAULT_MODE_COUNT} without --fmax; "
                        "with --fmax: at most COUNT below it)")
    p.add_argument("--order", type=_order, default=0,
                   help="circumferential order m: 0 axisymmetric (default), 1 with the disc's rocking and "
                        "lateral modes, 2, 3, ... (three-dimensional modes; none radiates on axis)")


def _modes_text(res) -> str:
    lines = [f"{'mode':>4}  {'f [Hz]':>10}  kind"]
    lines += [f"{i + 1:4d}  {f:10.2f}  {k}" for i, (f, k) in enumerate(zip(res["frequencies_hz"], res["kinds"]))]
    return "\n".join(lines)


@command("modes", "eigenfrequencies and mode shapes of the linearised plant at a bias (Eq. 19, Fig. 3)", _modes_args,
         _modes_text, options=("air_loading",))
def run_modes(args, params):
    from conedea_plant import ConeDEA
    from conedea_plant.air_loading import air_load, modes_in_air
    from conedea_plant.linear import linearize, modes
    from conedea.report import plots

    if args.fmax is not None and not args.fmax > 0:
        raise UsageError(f"--fmax {args.fmax} Hz must be > 0")
    model = ConeDEA(params)
    lin = linearize(model, args.bias)
    count = args.count if (args.count is not None or args.fmax is not None) else DEFAULT_MODE_COUNT
    if args.order:
        if args.options.air_loading:
            raise UsageError("--air-loading is for the axisymmetric modes (--order 0); the air load of "
                             "order m >= 1 is not modelled")
        return _modes_of_order(args, params, model, lin.equilibrium, count)
    if args.options.air_loading:
        md = modes_in_air(lin, air_load(model, lin.equilibrium.q), count=count, fmax=args.fmax)
    else:
        md = modes(lin, count=count, fmax=args.fmax)
    shapes = [model.edge_displacements(md.shapes[:, i]) for i in range(md.frequencies_hz.size)] if args.plot else []
    return ModesResult(md.frequencies_hz, list(md.kinds), md.shapes.T, model.state_names(), args.options.air_loading,
                       lin.equilibrium.nodes, shapes, params.r_i,
                       f"Mode shapes at V0 = {args.bias:g} V, n = {params.n}" + (", in air" if args.options.air_loading
                                                                                 else "") + " (Fig. 3)")


def _modes_of_order(args, params, model, eq, count):
    """``modes --order m`` (m >= 1): :mod:`conedea_plant.circumferential`; the plot shows the
    amplitudes (U_j, V_j) of each edge in the meridian plane Theta = 0."""
    import numpy as np

    from conedea_plant.circumferential import edge_map, order_modes

    from conedea.report import plots

    md = order_modes(model, eq.q, args.bias, args.order, count=count)
    keep = np.arange(md.frequencies_hz.size)
    if args.fmax is not None:
        keep = keep[md.frequencies_hz < args.fmax]
    T, names = edge_map(model, args.order)
    shapes = []
    if args.plot:
        edges = (T @ md.shapes).reshape(params.n + 1, 3, -1)
        shapes = [(edges[:, 0, i], edges[:, 1, i]) for i in keep]
    result = ModesResult(md.frequencies_hz[keep], [md.kinds[i] for i in keep], md.shapes[:, keep].T, names, False,
                         eq.nodes, shapes, params.r_i, f"Modes of order m = {args.order} at V0 = {args.bias:g} V, "
                                                       f"n = {params.n} (meridian Theta = 0)")
    result["order"] = args.order
    return result


def _limits_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", type=finite_float, default=0.0, help="external axial force on the disc F [N]")
    p.add_argument("--tolerance", type=finite_float, default=0.5, help="accuracy of the limit voltage [V]")


def _limits_text(res) -> str:
    return (f"stable static equilibria up to V = {res['limit_voltage_V']:.1f} V (+- {res['tolerance_V']:.2g} V): "
            f"{res['reason']}\n"
            f"at the limit: z_disc = {res['z_disc_m'] * 1e3:.4f} mm, largest field {res['max_field_V_per_m'] / 1e6:.1f} kV/mm\n"
            + ("no breakdown check (E_b = 0)" if res["breakdown_field_V_per_m"] is None else
               f"dielectric strength E_b = {res['breakdown_field_V_per_m'] / 1e6:.1f} kV/mm: " +
               ("not reached below the limit" if res["breakdown_voltage_V"] is None else
                f"breakdown at V = {res['breakdown_voltage_V']:.1f} V")
               + f"; first: {res['first']}"))


@command("limits", "the largest voltage with a stable static equilibrium, and why the branch ends there",
         _limits_args, _limits_text)
def run_limits(args, params):
    import numpy as np

    from conedea_plant import ConeDEA
    from conedea_plant.statics import breakdown_voltage, equilibrium, limit_point

    if not args.tolerance > 0:
        raise UsageError(f"--tolerance {args.tolerance} must be > 0")
    model = ConeDEA(params)
    lp = limit_point(model, args.force, tolerance=args.tolerance)
    v_b = breakdown_voltage(model, lp, args.force, tolerance=args.tolerance)
    voltages = z_disc = None
    if args.plot:  # the branch for the figure, by continuation from 0 V to the last stable voltage
        voltages = np.append(np.linspace(0.0, lp.voltage, LIMIT_BRANCH_POINTS)[:-1], lp.voltage)
        eq, z_disc = None, []
        for V in voltages[:-1]:
            eq = equilibrium(model, float(V), args.force, start=eq)
            z_disc.append(eq.z_disc)
        z_disc = np.append(z_disc, lp.last.z_disc)
    return LimitsResult(lp.voltage, lp.tolerance, lp.reason, lp.last.z_disc,
                        float(max(model.element_fields(lp.last.q, lp.voltage))), args.force,
                        params.E_b if params.E_b > 0 else None, v_b, "limit" if v_b is None else "breakdown",
                        voltages, z_disc, f"Stable static equilibria up to the limit, n = {params.n}, F = {args.force:g} N")


#: voltages of the branch drawn by ``limits --plot``
LIMIT_BRANCH_POINTS = 41

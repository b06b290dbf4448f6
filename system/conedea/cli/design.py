"""Designer commands: ``sensitivity``, ``fit``, ``design`` and ``study`` (see :mod:`conedea.design`)."""

from __future__ import annotations

import argparse


from conedea.cli.common import UsageError, command, finite_float, frequency_hz, point_count, positive_int, worker_count


def _band(p: argparse.ArgumentParser, points: int = 200) -> None:
    p.add_argument("--frequency", type=frequency_hz, action="append", default=None, metavar="F",
                   help="a frequency [Hz] (repeatable; replaces the --fmin/--fmax/--points band)")
    p.add_argument("--fmin", type=frequency_hz, default=20.0, help="lowest frequency [Hz] (default 20)")
    p.add_argument("--fmax", type=frequency_hz, default=3000.0, help="highest frequency [Hz] (default 3000)")
    p.add_argument("--points", type=point_count, default=points, help=f"log-spaced frequencies (default {points})")


def _level(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bias", type=finite_float, default=1500.0, help="bias V0 [V] (default 1500)")
    p.add_argument("--amplitude", type=finite_float, default=200.0, help="amplitude Va [V] (default 200)")
    p.add_argument("--disc", action="store_true", help="include the disc's radiation (off by default, as Eq. 11)")


def _parallel(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=worker_count, default=None, help="parallel processes (default: every core)")
    p.add_argument("--dask", metavar="tcp://HOST:PORT", default=None, help="run the evaluations on a Dask cluster")


def _quantity(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quantity", choices=["spl", "thd", "modes", "z_disc"], default="spl",
                   help="spl [dB], thd [ratio], modes [Hz] or z_disc [m] (default spl)")
    p.add_argument("--modes", type=positive_int, default=9, dest="mode_count", help="modes for --quantity modes (default 9)")


def _names(text: str, what: str) -> list[str]:
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise UsageError(f"{what} names no parameter (e.g. t0,k_e)")
    return names


def _bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    import numpy as np

    out = {}
    for item in items:
        try:
            name, rng = item.split("=", 1)
            lo, hi = (float(v) for v in rng.split(":"))
        except ValueError:
            raise UsageError(f"--bounds '{item}' is not NAME=LO:HI") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise UsageError(f"--bounds {item}: needs finite LO < HI")
        out[name.strip()] = (lo, hi)
    return out


def _spec(args, name: str | None = None):
    import numpy as np

    from conedea.design.quantities import QuantitySpec

    name = name or args.quantity
    if name in ("spl", "thd"):
        if args.frequency:
            freqs = tuple(args.frequency)
        else:
            if not 0 < args.fmin < args.fmax:
                raise UsageError(f"the band needs 0 < --fmin < --fmax (got {args.fmin:g} .. {args.fmax:g} Hz)")
            points = args.points if name == "spl" else min(args.points, 12)
            freqs = tuple(np.geomspace(args.fmin, args.fmax, points).tolist())
    else:
        freqs = ()
    return QuantitySpec(name, args.bias, args.amplitude, freqs, getattr(args, "mode_count", 9), args.disc)


def _save(result, path) -> None:
    from conedea.report.plots import save

    save(result.plot(), path)


def _write_parameters(params, path: str, header: str) -> None:
    from conedea.design.files import parameters_toml
    from conedea.io import write_text

    write_text(path, parameters_toml(params, header), "the parameter file")


def _check_out(args) -> None:
    """Before the work: the parameter file ``--out`` can be written and is none of the inputs."""
    if args.out:
        from conedea.io import check_not_input, check_writable

        check_not_input(args.out, *[p for p in (args.params, getattr(args, "file", None)) if p])
        check_writable(args.out, "the parameter file")


def _finish(result, args, params, header: str) -> dict:
    """The result as a dict; its parameter set written to ``--out`` and its figure to ``--plot`` if asked."""
    out = result.to_dict()
    if args.out:
        _write_parameters(params, args.out, header)
        out["written"] = args.out
    if args.plot:
        _save(result, args.plot)
    return out


# ------------------------------------------------------------------------------------ sensitivity
def _sens_args(p):
    _quantity(p)
    _band(p)
    _level(p)
    p.add_argument("--wrt", required=True, help="comma-separated parameters, e.g. t0,lambda_p,k_e")
    p.add_argument("--method", choices=["auto", "central", "direct"], default="auto",
                   help="direct (implicit function theorem; z_disc, modes) or central differences (default: auto)")
    _parallel(p)


def _sens_text(res) -> str:
    import numpy as np

    lines = [f"d{res['quantity']}/d ln p [{res['sensitivity_unit']}] ({res['method']} method), V0 = {res['bias_V']:g} V"]
    for name, d in res["sensitivities"].items():
        if isinstance(d, list):
            i = int(np.argmax(np.abs(d)))
            where = f" at {res['frequencies_hz'][i]:g} Hz" if res["frequencies_hz"] else f" (mode {i + 1})"
            lines.append(f"  {name:10s} largest {d[i]: .4g}{where}")
        else:
            lines.append(f"  {name:10s} {d: .4g}")
    return "\n".join(lines)


@command("sensitivity", "derivatives dQ/d ln p of SPL, THD, modes or z_disc with respect to parameters", _sens_args, _sens_text)
def run_sensitivity(args, params):
    from conedea.design.sensitivity import sensitivities

    res = sensitivities(params, _spec(args), _names(args.wrt, "--wrt"), args.method, args.workers, args.dask)
    if args.plot:
        _save(res, args.plot)
    return res.to_dict()


# -------------------------------------------------------------------------------------------- fit
def _fit_args(p):
    p.add_argument("file", help="the measurement: REW text export or CSV with a header")
    p.add_argument("--vary", required=True, help="comma-separated parameters to fit, e.g. t0,k_e")
    p.add_argument("--kind", choices=["spl", "admittance"], default="spl", help="what was measured (default spl)")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="bounds of a fitted parameter, SI (default: p0/5 .. 5 p0)")
    p.add_argument("--starts", type=positive_int, default=4, help="starting points of the least squares (default 4)")
    p.add_argument("--use-phase", action="store_true", help="fit the phase too (delay h_r/c0 removed from the model)")
    p.add_argument("--seed", type=int, default=0, help="seed of the extra starting points (default 0)")
    p.add_argument("--out", default=None, metavar="FITTED.toml", help="write the fitted parameter set here")
    _level(p)


def _fit_text(res) -> str:
    lines = [f"fit of {res['kind']} to {res['source']}: rms residual {res['residual_rms_db']:.3f} dB "
             f"({res['starts']} starts, {res['evaluations']} evaluations)"]
    for k, v in res["parameters"].items():
        lo, hi = res["confidence_intervals_95"][k]
        lines.append(f"  {k:10s} {v:.6g} ± {res['standard_errors'][k]:.3g}   95 %: {lo:.6g} .. {hi:.6g}   (start {res['nominal'][k]:.6g})")
    if res.get("written"):
        lines.append(f"fitted parameter set written to {res['written']}")
    return "\n".join(lines)


@command("fit", "identify parameters from a measured SPL curve or electrical admittance", _fit_args, _fit_text)
def run_fit(args, params):
    from conedea.design.fit import fit
    from conedea.design.measurement import read_measurement

    _check_out(args)
    meas = read_measurement(args.file)
    res = fit(params, meas, _names(args.vary, "--vary"), args.kind, args.bias, args.amplitude, _bounds(args.bounds),
              args.starts, args.use_phase, args.seed)
    return _finish(res, args, res.fitted, f"fitted by conedea fit to {args.file}: {', '.join(res.names)}\n"
                                          f"rms residual {res.rms_residual_db:.3f} dB")


# ----------------------------------------------------------------------------------------- design
def _design_args(p):
    p.add_argument("--objective", choices=["flat-spl", "max-spl", "min-thd"], required=True,
                   help="flattest SPL (std of the dB curve), highest mean SPL, or lowest mean THD over the band")
    p.add_argument("--vary", required=True, help="comma-separated parameters to optimise")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI", help="bounds, SI (default p0/5 .. 5 p0)")
    p.add_argument("--fmin", type=frequency_hz, default=100.0, help="lowest frequency of the band [Hz] (default 100)")
    p.add_argument("--fmax", type=frequency_hz, default=3000.0, help="highest frequency of the band [Hz] (default 3000)")
    p.add_argument("--points", type=point_count, default=60, help="log-spaced SPL frequencies (default 60)")
    p.add_argument("--iterations", type=positive_int, default=30, help="optimiser iterations at most (default 30)")
    p.add_argument("--out", default=None, metavar="DESIGN.toml", help="write the optimised parameter set here")
    _level(p)


def _design_text(res) -> str:
    lines = [f"{res['objective']} ({res['objective_sense']}): {res['objective_before']:.4g} -> {res['objective_after']:.4g} "
             f"{res['objective_unit']} in {res['iterations']} iterations ({res['optimiser']})"]
    for k, v in res["parameters_after"].items():
        lines.append(f"  {k:10s} {res['parameters_before'][k]:.6g} -> {v:.6g}")
    lines.append("constraints at V0 + Va (>= 0 holds): " + ", ".join(f"{k} {v:.3g}" for k, v in res["constraints_after"].items()))
    lines.append("active: " + (", ".join(res["active_constraints"]) or "none"))
    if res.get("written"):
        lines.append(f"optimised parameter set written to {res['written']}")
    return "\n".join(lines)


@command("design", "optimise parameters for a flat or loud SPL or a low THD, keeping the design stable", _design_args, _design_text)
def run_design(args, params):
    from conedea.design.optimise import design

    _check_out(args)
    res = design(params, args.objective, _names(args.vary, "--vary"), args.fmin, args.fmax, args.bias, args.amplitude,
                 args.points, _bounds(args.bounds), args.iterations)
    return _finish(res, args, res.after, f"optimised by conedea design for {args.objective} over "
                                         f"{args.fmin:g}-{args.fmax:g} Hz: {', '.join(res.names)}")


# ------------------------------------------------------------------------------------------ study
def _study_args(p):
    _quantity(p)
    _band(p, points=60)
    _level(p)
    p.add_argument("--samples", type=positive_int, required=True, help="number of Monte Carlo samples")
    p.add_argument("--vary", required=True, help='tolerances, e.g. "t0=5%%,lambda_p=2%%,k_e=45:55" (normal or uniform)')
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0): the same seed, the same samples")
    p.add_argument("--out", default=None, help="folder of the resumable per-sample results")
    _parallel(p)


def _study_text(res) -> str:
    import numpy as np

    st = res["statistics"]
    lines = [f"{res['succeeded']} of {res['samples']} samples ({res['failed']} failed), seed {res['seed']}: "
             + "; ".join(res["tolerances"])]
    if res["first_error"]:
        lines.append(f"first failure: {res['first_error']}")
    if st:
        i = 0 if len(st["mean"]) == 1 else int(np.argmax(st["std"]))
        where = f" at {res['frequencies_hz'][i]:g} Hz" if res["frequencies_hz"] else (f" (mode {i + 1})" if res["quantity"] == "modes" else "")
        lines.append(f"{res['quantity']} [{res['unit']}]{where}: nominal {res['nominal'][i]:.5g}, mean {st['mean'][i]:.5g}, "
                     f"std {st['std'][i]:.3g}, 5/50/95 %: {st['p5'][i]:.5g} / {st['p50'][i]:.5g} / {st['p95'][i]:.5g}")
    return "\n".join(lines)


@command("study", "Monte Carlo over manufacturing tolerances: the spread of SPL, THD, modes or z_disc", _study_args, _study_text)
def run_study_command(args, params):
    from conedea.design.study import parse_tolerances, run_study
    from conedea.report.progress import Progress

    spec = _spec(args)
    with Progress("study", args.samples) as progress:
        res = run_study(params, spec, parse_tolerances(args.vary), args.samples, args.seed, args.out, args.workers,
                        args.dask, progress.update)
    if args.plot:
        _save(res, args.plot)
    return res.to_dict()

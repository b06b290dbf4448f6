"""The ``conedea`` command line.

Every command takes the same speaker options (``--params FILE``, ``--set NAME=VALUE``,
``--elements N``) and output options (``--json`` for a machine-readable result on stdout and
nothing else there, ``--plot FILE.png``). Commands live in the modules of ``COMMAND_MODULES``; each
registers itself with :func:`command`. A bad input exits with status 2 and one line on stderr
naming the problem; an unexpected failure exits with status 1. A warning of conedea's own
(:class:`~conedea_plant.errors.ConedeaWarning`, e.g. frequencies beyond what the elements resolve)
is printed as one line ``conedea: warning: ...`` on stderr, never on stdout.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from pathlib import Path
from typing import Any

from conedea_plant import ConedeaError, ConedeaWarning, Parameters

from conedea.io import check_writable, dumps, matplotlib_config_place
from conedea.results import Result
from conedea.cli.common import (_COMMANDS, Command, UsageError, _Parser, command_options, fidelity_options,
                                speaker_options, speaker_parameters)

#: commands that take --accuracy: the result field refined, whether its error is relative (else
#: in its own units, dB), how many entries are compared, and the first and largest element counts
ACCURACY = {"static": ("z_disc_m", True, None, 5, 2560), "modes": ("frequencies_hz", True, 8, 10, 5120),
            "spl": ("spl_db", False, None, 10, 1280), "thd": ("thd", True, None, 10, 1280)}

#: modules whose import registers commands (one per domain of results)
COMMAND_MODULES = ["conedea.cli.plant", "conedea.cli.linear", "conedea.cli.thd", "conedea.cli.system", "conedea.cli.paper",
                   "conedea.cli.design", "conedea.cli.acoustic"]

#: every command: its module and one-line help. The parser imports only the module of the command
#: used (``conedea --help`` imports none), so that help and a bad argument come at once; a test
#: checks this index against what the modules register.
COMMAND_INDEX = {
    "static": ("conedea.cli.plant", "static equilibrium at a voltage and disc force (Fig. 2a)"),
    "force-displacement": ("conedea.cli.plant", "force on the disc against its position at fixed voltage (Fig. 2b)"),
    "modes": ("conedea.cli.plant", "eigenfrequencies and mode shapes of the linearised plant at a bias (Eq. 19, Fig. 3)"),
    "limits": ("conedea.cli.plant", "the largest voltage with a stable static equilibrium, and why the branch ends there"),
    "spl": ("conedea.cli.linear", "SPL at the on-axis receptor against frequency, linear analysis (Fig. 4a-b)"),
    "bode": ("conedea.cli.linear", "Bode plot of voltage to disc displacement, pressure or current at a bias (Sect. 4.2)"),
    "thd": ("conedea.cli.thd", "total harmonic distortion of the pressure at one drive point (Eq. 20)"),
    "thd-sweep": ("conedea.cli.thd", "SPL and THD against frequency for several drives (Fig. 7), resumable and parallel"),
    "imd": ("conedea.cli.thd", "modulation distortion of the f2 tone by f1 under a two-tone drive (IEC 60268-5)"),
    "simulate": ("conedea.cli.system", "run a scene: the results it names, by the cheapest models that deliver them"),
    "play": ("conedea.cli.system", "play a WAV file through the co-simulated speaker into a WAV of the predicted pressure"),
    "build-fmus": ("conedea.cli.system", "build the driver, DEA and radiator FMUs for the speaker's number of elements"),
    "paper": ("conedea.cli.paper", "every result of the paper's Sect. 4 for the speaker, with a report"),
    "sensitivity": ("conedea.cli.design", "derivatives dQ/d ln p of SPL, THD, modes or z_disc with respect to parameters"),
    "fit": ("conedea.cli.design", "identify parameters from a measured SPL curve or electrical admittance"),
    "design": ("conedea.cli.design", "optimise parameters for a flat or loud SPL or a low THD, keeping the design stable"),
    "study": ("conedea.cli.design", "Monte Carlo over manufacturing tolerances: the spread of SPL, THD, modes or z_disc"),
    "directivity": ("conedea.cli.acoustic",
                    "SPL against the angle from the axis at h_r, and the directivity index (linear analysis)"),
}


class _DefaultsFormatter(argparse.HelpFormatter):
    """Help that shows every default (unless the help already names it)."""

    def _get_help_string(self, action) -> str:
        text = action.help or ""
        default = action.default
        if ("default" not in text and "%(default)" not in text and default not in (None, False, [], argparse.SUPPRESS)
                and action.option_strings):
            text += " (default: %(default)s)"
        return text


def _chosen(argv: list[str] | None) -> str | None:
    """The command named on the command line (the first word that is not an option)."""
    for word in sys.argv[1:] if argv is None else argv:
        if not word.startswith("-"):
            return word
    return None


def build_parser(argv: list[str] | None = None, every: bool = False) -> argparse.ArgumentParser:
    """The parser; the arguments of the command that ``argv`` names only (of all with ``every``)."""
    chosen = _chosen(argv)
    parser = _Parser(prog="conedea", description="Cone dielectric elastomer loudspeaker model",
                     formatter_class=_DefaultsFormatter)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (module, help_text) in COMMAND_INDEX.items():
        p = sub.add_parser(name, help=help_text, description=help_text, formatter_class=_DefaultsFormatter)
        if every or name == chosen:
            importlib.import_module(module)
            cmd = _COMMANDS[name]
            cmd.add_arguments(p)
            fidelity_options(p, cmd)
            speaker_options(p, accuracy=name in ACCURACY, plots=cmd.plots)
    return parser


def _run_to_accuracy(cmd: Command, args: argparse.Namespace, params: Parameters) -> dict[str, Any]:
    """Run ``cmd`` for n = n0, 2 n0, ... until the error estimate of the observed convergence meets
    ``--accuracy`` (:func:`conedea.analysis.convergence.refine`): the finest run's result, its field
    replaced by the extrapolated value where that is the more accurate, with ``error_estimate``."""
    import math

    import numpy as np

    from conedea.analysis.convergence import refine

    if cmd.name not in ACCURACY:
        raise UsageError(f"--accuracy is not available for '{cmd.name}' (only {', '.join(ACCURACY)})")
    if args.elements is not None:
        raise UsageError("--accuracy chooses the number of elements: give --accuracy or --elements, not both")
    if not 0 < args.accuracy < 1:
        raise UsageError(f"--accuracy {args.accuracy} must be a relative error in (0, 1), e.g. 1e-2 for 1 %")
    key, relative, entries, start, largest = ACCURACY[cmd.name]
    target = args.accuracy if relative else 20.0 * math.log10(1.0 + args.accuracy)
    runs: dict[int, dict[str, Any]] = {}

    def compute(n: int) -> np.ndarray:
        runs[n] = cmd.run(args, params.replace(n=n))
        values = np.atleast_1d(np.asarray(runs[n][key], dtype=float))
        return values[:entries] if entries else values

    res = refine(compute, target, start, largest, relative, progress=_progress_line)
    result = runs[res.elements]
    if res.extrapolated:
        value = np.array(result[key], dtype=float)
        flat = np.atleast_1d(value)
        flat[: res.value.size] = res.value
        result[key] = float(flat[0]) if value.ndim == 0 else flat
    result["error_estimate"] = res.error_estimate
    result["accuracy"] = {"target": args.accuracy, "target_in_units": target,
                          "units": "relative" if relative else "dB", **res.summary()}
    return result


def _progress_line(text: str) -> None:
    """One line per refinement level on a terminal's stderr (logs and pipes stay clean)."""
    if sys.stderr.isatty():
        print(f"conedea: accuracy: {text}", file=sys.stderr, flush=True)


def _one_line(exc: ConedeaError) -> str:
    """The error as one line. A co-simulation failure carries the FMU's log: its first error entry
    (which names the quantity) follows the failure's own first line."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()] or [type(exc).__name__]
    log = getattr(exc, "log", None)
    if log:
        errors = [e for e in log if e.startswith(("[error]", "[discard]", "[fatal]"))]
        cause = (errors or log)[0].split("] ", 1)[-1]
        return f"{lines[0]}: {cause}"
    return "; ".join(lines)


def _print_warnings(caught: list[warnings.WarningMessage], failed: bool) -> None:
    """conedea's own warnings as one line each on stderr (repeats once). NumPy's floating-point
    RuntimeWarnings (overflow, division by zero, invalid values) as one line each naming where,
    and none when the command failed anyway (its error line says what went wrong); other
    warnings as Python shows them."""
    seen = set()
    for w in caught:
        if issubclass(w.category, ConedeaWarning):
            text = " ".join(str(w.message).split())
        elif issubclass(w.category, RuntimeWarning):
            if failed:
                continue
            text = (f"floating-point trouble: {' '.join(str(w.message).split())} "
                    f"(in {Path(w.filename).name}, line {w.lineno}); check the result")
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            continue
        if text not in seen:
            seen.add(text)
            print(f"conedea: warning: {text}", file=sys.stderr)


def _foreign_error(exc: Exception) -> str | None:
    """One line for the failures of other libraries that bad inputs cause, or None (a bug: the
    traceback is shown)."""
    name = type(exc).__name__
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        return f"{where}{exc.strerror or exc}"
    if isinstance(exc, MemoryError) or name == "_ArrayMemoryError":
        return f"out of memory ({exc}); ask for fewer points, elements or steps"
    if name == "LinAlgError":
        return f"linear algebra failed: {exc} (the parameters make the system singular or ill-conditioned)"
    if isinstance(exc, RuntimeError) and "no locator available" in str(exc):  # numba's cache=True
        return (f"cannot cache the compiled model: {exc}; set NUMBA_CACHE_DIR to a writable folder "
                "(it defaults to one beside the installed package)")
    if isinstance(exc, (OverflowError, FloatingPointError, ZeroDivisionError)):
        return f"numerical failure: {exc} (the parameters are beyond what the model computes in floating point)"
    return None


def main(argv: list[str] | None = None) -> int:
    from conedea.interrupt import terminate_as_interrupt

    with terminate_as_interrupt():  # SIGTERM keeps what was computed, as SIGINT does
        return _main(argv)


def _main(argv: list[str] | None) -> int:
    try:
        parser = build_parser(argv)
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help(sys.stderr)
            return 2
        cmd = _COMMANDS[args.command]
        matplotlib_config_place()  # python-control imports matplotlib too: before any of the work
        args.options = command_options(cmd, args)
        params = speaker_parameters(args)
        if getattr(args, "plot", None):  # before the work: a figure that cannot be written is refused now
            from conedea.report.plots import check_format

            check_writable(args.plot, "the figure")
            check_format(args.plot)
        caught: list[warnings.WarningMessage] = []
        failed = True
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ConedeaWarning)
                if getattr(args, "accuracy", None) is not None:
                    result = _run_to_accuracy(cmd, args, params)
                else:
                    result = cmd.run(args, params)
                if isinstance(result, Result):
                    if getattr(args, "plot", None):
                        result.save_plot(args.plot)  # the one place a command's figure is written
                    result = result.to_dict()
                failed = False
        finally:  # outside the recording context: re-issued warnings must not be recorded again
            _print_warnings(caught, failed)
    except ConedeaError as exc:
        print(f"conedea: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        from conedea.interrupt import signal_number

        signum = signal_number(exc)
        print("conedea: interrupted" + (" (SIGTERM)" if signum == 15 else ""), file=sys.stderr)
        return 128 + signum  # the shell's status of a process ended by the signal: 130 SIGINT, 143 SIGTERM
    except Exception as exc:
        line = _foreign_error(exc)
        if line is None:
            raise
        print(f"conedea: error: {line}", file=sys.stderr)
        return 2
    try:
        if args.json:
            sys.stdout.write(dumps(result) + "\n")  # strict JSON: NaN and +-inf as null
        else:
            print(cmd.text(result))
            if getattr(args, "accuracy", None) is not None:
                acc = result["accuracy"]
                order = acc["observed_order"]
                print(f"accuracy: target {acc['target']:g}: error estimate {acc['error_estimate']:.3g} "
                      f"{acc['units']} at n = {acc['elements']} ("
                      + ("Richardson-extrapolated, " if acc["extrapolated"] else "")
                      + (f"observed order {order:.2f}, " if order is not None else "")
                      + "n = " + ", ".join(str(lv["elements"]) for lv in acc["levels"]) + ")"
                      + ("" if acc["reached"] else "; target NOT reached"))
            if getattr(args, "plot", None):
                print(f"figure written to {args.plot}")
        sys.stdout.flush()
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error of ours
        sys.stderr.close()
    # a command whose work partly failed (paper: a figure) says so in its status, after its output
    return int(result.get("exit_status", 0)) if isinstance(result, dict) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

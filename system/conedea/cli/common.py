"""What every command shares: the registry of commands (:func:`command`), argument types, the speaker
and output options, and the parameter set a command line names. Command modules import this; the
application (:mod:`conedea.cli.app`) imports them."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from typing import Any, Callable

from conedea_plant import ConedeaError, Parameters, default_parameters, load_parameters
from conedea_plant.parameters import apply_overrides

from conedea.budget import MAX_POINTS


class UsageError(ConedeaError, ValueError):
    """A bad command line."""


@dataclass(frozen=True)
class Command:
    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, Parameters], dict[str, Any]]
    text: Callable[[dict[str, Any]], str]


_COMMANDS: dict[str, Command] = {}


def command(name: str, help: str, add_arguments: Callable[[argparse.ArgumentParser], None],
            text: Callable[[dict[str, Any]], str]):
    """Register ``run(args, params) -> result dict`` as the command ``name``.

    ``text(result)`` renders the result for a person (without ``--json``).
    """

    def register(run):
        _COMMANDS[name] = Command(name, help, add_arguments, run, text)
        return run

    return register


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2, no usage dump; the command once
        where = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        raise UsageError(f"{where}: {message}" if where else message)


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def point_count(text: str) -> int:
    """A number of points (>= 1, within :data:`conedea.budget.MAX_POINTS`)."""
    value = positive_int(text)
    if value > MAX_POINTS:
        raise argparse.ArgumentTypeError(f"{value} points exceed the budget of {MAX_POINTS}")
    return value


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text} is not finite")
    return value


def speaker_options(parser: argparse.ArgumentParser, accuracy: bool = True) -> None:
    group = parser.add_argument_group("speaker")
    group.add_argument("--params", metavar="FILE", help="TOML parameter file in SI units (default: Table 1)")
    group.add_argument("--set", metavar="NAME=VALUE", action="append", default=[], dest="overrides",
                       help="override one parameter, SI units (repeatable)")
    group.add_argument("--elements", metavar="N", type=positive_int, help="number of membrane elements n")
    if accuracy:  # only where the command takes it
        group.add_argument("--accuracy", metavar="REL", type=finite_float, default=None,
                           help="relative accuracy wanted (e.g. 1e-2): doubles the elements until the error estimate "
                                "from the observed convergence meets it, Richardson-extrapolated where that is "
                                "more accurate; reports error_estimate (static, modes, spl, thd)")
    out = parser.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print the result as JSON on stdout (nothing else)")
    out.add_argument("--plot", metavar="FILE.png", help="draw the result into a PNG file")


def speaker_parameters(args: argparse.Namespace) -> Parameters:
    params = load_parameters(args.params) if args.params else default_parameters()
    overrides = list(args.overrides)
    if args.elements is not None:
        overrides.append(f"n={args.elements}")
    return apply_overrides(params, overrides) if overrides else params

"""What every command shares: the registry of commands (:func:`command`), argument types, the speaker
and output options, and the parameter set a command line names. Command modules import this; the
application (:mod:`conedea.cli.app`) imports them."""

from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable

from conedea_plant import ConedeaError, Parameters, default_parameters, load_parameters
from conedea_plant.options import OPTIONS, OptionError, Options, option
from conedea_plant.parameters import apply_overrides

from conedea.budget import MAX_FREQUENCY_HZ, MAX_POINTS, MIN_FREQUENCY_HZ, WORKERS_PER_CORE, max_workers


class UsageError(ConedeaError, ValueError):
    """A bad command line."""


@dataclass(frozen=True)
class Command:
    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, Parameters], dict[str, Any]]
    text: Callable[[dict[str, Any]], str]
    options: dict[str, Any] = field(default_factory=dict)  # fidelity option -> this command's default
    aliases: dict[str, tuple[str, ...]] = field(default_factory=dict)  # option -> further flags
    plots: bool = True  # offers --plot (a command with nothing to draw does not)


_COMMANDS: dict[str, Command] = {}

#: flags every command spells the same way for a fidelity option, besides ``--NAME``
ALIASES = {"disc_radiation": ("--disc",)}


def command(name: str, help: str, add_arguments: Callable[[argparse.ArgumentParser], None],
            text: Callable[[dict[str, Any]], str], options: dict[str, Any] | tuple[str, ...] = (),
            aliases: dict[str, tuple[str, ...]] | None = None, plots: bool = True):
    """Register ``run(args, params) -> result`` as the command ``name``.

    ``text(result)`` renders the result for a person (without ``--json``). ``options`` names the
    fidelity options (:mod:`conedea_plant.options`) the command reads, each with the command's own
    default (None: the table's); they become flags ``--NAME`` (plus ``aliases``) and reach ``run``
    as ``args.options``, one :class:`~conedea_plant.options.Options`.
    """
    defaults = dict.fromkeys(options) if isinstance(options, tuple) else dict(options)
    for opt in defaults:
        option(opt)  # a misspelt option name fails at import, not at a user's call

    def register(run):
        _COMMANDS[name] = Command(name, help, add_arguments, run, text, defaults, dict(aliases or {}), plots)
        return run

    return register


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # a negative number in exponent form (--voltage -5e3) is a value, not an option (argparse
        # knows only -5 and -5.0)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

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


def worker_count(text: str) -> int:
    """A number of worker processes (>= 1, within :func:`conedea.budget.max_workers`)."""
    value = positive_int(text)
    if value > max_workers():
        raise argparse.ArgumentTypeError(f"{value} processes exceed the budget of {max_workers()} ({WORKERS_PER_CORE} "
                                          "per core of this machine)")
    return value


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text} is not finite")
    return value


def frequency_hz(text: str) -> float:
    """A frequency [Hz]: a finite number; a positive one within [MIN_FREQUENCY_HZ, MAX_FREQUENCY_HZ]
    (zero and negative ones are left to the command, whose message names the quantity)."""
    value = finite_float(text)
    if 0 < value < MIN_FREQUENCY_HZ or value > MAX_FREQUENCY_HZ:
        raise argparse.ArgumentTypeError(f"{value:g} Hz is outside {MIN_FREQUENCY_HZ:g} to {MAX_FREQUENCY_HZ:g} Hz, "
                                          "the band the model computes in floating point")
    return value


def _option_type(spec):
    def parse(text: str):
        try:
            return spec.parse(text)
        except OptionError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = spec.name
    return parse


def fidelity_options(parser: argparse.ArgumentParser, cmd: Command) -> None:
    """The fidelity flags of the options ``cmd`` reads, generated from the options table."""
    if not cmd.options:
        return
    group = parser.add_argument_group("fidelity", "model choices trading speed for accuracy (docs/architecture.md)")
    for name in OPTIONS:  # in the table's order
        if name not in cmd.options:
            continue
        spec = OPTIONS[name]
        flags = [f"--{name.replace('_', '-')}", *ALIASES.get(name, ()), *cmd.aliases.get(name, ())]
        default = cmd.options[name] if cmd.options[name] is not None else spec.default
        shown = "" if default is None else f"; default {default}"
        if spec.kind is bool:
            group.add_argument(*flags, dest=f"option_{name}", action="store_true", default=None,
                               help=f"{spec.help}{shown.replace('True', 'on').replace('False', 'off')}")
            continue
        metavar = "{" + ",".join(spec.values) + "}" if spec.values else name.upper()
        unit = f" [{spec.unit}]" if spec.unit else ""
        group.add_argument(*flags, dest=f"option_{name}", metavar=metavar, type=_option_type(spec), default=None,
                           help=f"{spec.help}{unit}{shown}")


def command_options(cmd: Command, args: argparse.Namespace) -> Options:
    """The options given on the command line over the command's own defaults."""
    given = {name: getattr(args, f"option_{name}", None) for name in cmd.options}
    return Options({k: v for k, v in given.items() if v is not None}).with_defaults(
        **{k: v for k, v in cmd.options.items() if v is not None})


def speaker_options(parser: argparse.ArgumentParser, accuracy: bool = True, plots: bool = True) -> None:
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
    out.add_argument("--json", action="store_true",
                     help="print the result as JSON on stdout (nothing else; strict JSON: NaN and infinity as null)")
    if plots:
        out.add_argument("--plot", metavar="FILE.png", help="draw the result into a PNG file")


def speaker_parameters(args: argparse.Namespace) -> Parameters:
    params = load_parameters(args.params) if args.params is not None else default_parameters()
    overrides = list(args.overrides)
    if args.elements is not None:
        overrides.append(f"n={args.elements}")
    return apply_overrides(params, overrides) if overrides else params

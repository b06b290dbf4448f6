"""The command line's index of commands (which lets --help and a bad argument skip the heavy
imports) says what the command modules register, and the choices named without importing the
linear analysis are its own."""

import subprocess
import sys

from conedea.cli import app


def test_the_index_lists_every_registered_command_with_its_module_and_help():
    app.build_parser(every=True)
    from conedea.cli.common import _COMMANDS

    assert set(_COMMANDS) == set(app.COMMAND_INDEX)
    for name, cmd in _COMMANDS.items():
        assert app.COMMAND_INDEX[name] == (cmd.run.__module__, cmd.help), name


def test_the_linear_commands_choices_are_the_linear_analysis_own():
    from conedea.analysis.linear import BODE_OUTPUTS, SOLVERS
    from conedea.cli import linear

    assert linear.SOLVER_NAMES == tuple(SOLVERS) and linear.BODE_OUTPUT_NAMES == tuple(BODE_OUTPUTS)


def test_the_play_and_thd_choices_are_the_drives_and_the_wav_writer_own():
    from conedea_plant import drives
    from conedea_plant.drives import MAPPING_NAMES

    from conedea.cli import system, thd
    from conedea.report import audio

    assert system.DRIVE_MAPPINGS == tuple(MAPPING_NAMES) and thd.TONE_DRIVES == tuple(drives.names("tone"))
    assert (system.SAMPLE_FORMATS, system.SCALES) == (audio.SAMPLE_FORMATS, audio.SCALES)


def test_help_and_a_bad_argument_import_neither_numpy_nor_the_model():
    """Every command's --help and a bad argument (unknown flag, bad number, unknown or bad --set,
    a missing positional) answer before NumPy is imported (issue 13: <= 0.3 s,
    tests/benchmarks/bench_cli_startup.py)."""
    argvs = [["--help"], ["sing"], ["static", "--voltage", "x"], ["spl", "--points", "x"],
             ["static", "--set", "foo=1"], ["static", "--set", "k_e=x"], ["modes", "--elements", "0"],
             ["play", "a.wav"], ["play", "a.wav", "b.wav", "--bias", "x"], ["simulate"]]
    argvs += [[name, "--help"] for name in app.COMMAND_INDEX] + [[name, "--no-such-flag"] for name in app.COMMAND_INDEX]
    probe = ("import sys\nfrom conedea.cli import main\n"
             f"for argv in {argvs!r}:\n"
             "    try:\n        assert main(argv) == 2, argv\n    except SystemExit as e:\n        assert e.code == 0, argv\n"
             "print(sorted(m for m in ('numpy', 'conedea_plant.model', 'control') if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert run.stdout.strip().splitlines()[-1] == "[]", run.stderr


def test_accuracy_is_offered_only_where_it_is_accepted(capsys):
    code = app.main(["limits", "--accuracy", "1e-2"])
    assert code == 2 and "unrecognized arguments: --accuracy" in capsys.readouterr().err
    help_text = app.build_parser(["spl"])._subparsers._group_actions[0].choices["spl"].format_help()
    assert "--accuracy" in help_text and "(default: 1500" not in help_text
    modes_help = app.build_parser(["modes"])._subparsers._group_actions[0].choices["modes"].format_help()
    assert "default 1500" in modes_help

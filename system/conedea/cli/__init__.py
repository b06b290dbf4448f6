"""The ``conedea`` command line: :mod:`.common` (what every command shares), one module per group of
commands (:mod:`.plant`, :mod:`.linear`, :mod:`.thd`, :mod:`.system`, :mod:`.paper`) and the
application that parses and dispatches (:mod:`.app`)."""


def main(argv: list[str] | None = None) -> int:
    """The ``conedea`` entry point (imports the commands only when called)."""
    from conedea.cli.app import main as run

    return run(argv)

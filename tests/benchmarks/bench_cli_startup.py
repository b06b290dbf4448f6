"""How long ``conedea --help`` and a bad argument take, against Python doing nothing.

Runs each command in a fresh process several times, side by side with ``python -c pass``, and
prints the medians of the wall time and of the CPU time (user + system of the child, which a
loaded machine inflates much less than the wall time) and the wall time conedea adds. Usage:
``python tests/benchmarks/bench_cli_startup.py [REPEATS]``. Quote the figures with the machine's load.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

COMMANDS = [
    ["-c", "pass"],
    ["-m", "conedea", "--help"],
    ["-m", "conedea", "sing"],
    ["-m", "conedea", "static", "--voltage", "x"],
    ["-m", "conedea", "spl", "--points", "x"],
    ["-m", "conedea", "play", "--help"],
    ["-m", "conedea", "simulate", "--help"],
    ["-m", "conedea", "thd", "--help"],
    ["-m", "conedea", "build-fmus", "--help"],
    ["-m", "conedea", "thd", "--drive", "saw"],
    ["-m", "conedea", "play", "a.wav", "b.wav", "--bias", "x"],
    ["-m", "conedea", "static", "--set", "foo=1"],
    ["-m", "conedea", "modes", "--no-such-flag"],
]


def main(repeats: int = 7) -> None:
    times = {tuple(c): [] for c in COMMANDS}
    cpu = {tuple(c): [] for c in COMMANDS}
    for _ in range(repeats):  # interleaved, so that a change in the machine's load hits all alike
        for c in COMMANDS:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t = time.perf_counter()
            subprocess.run([sys.executable, *c], capture_output=True)
            times[tuple(c)].append(time.perf_counter() - t)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu[tuple(c)].append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    base = statistics.median(times[("-c", "pass")])
    print(f"median of {repeats} runs, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; "
          f"python -c pass: {base:.3f} s wall, {statistics.median(cpu[('-c', 'pass')]):.3f} s CPU")
    for c in COMMANDS[1:]:
        m = statistics.median(times[tuple(c)])
        print(f"{' '.join(c[1:]):40s} {m:6.3f} s wall (+{m - base:.3f} s over python), "
              f"{statistics.median(cpu[tuple(c)]):6.3f} s CPU")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("repeats", type=int, nargs="?", default=7, help="runs of each command (default 7)")
    main(parser.parse_args().repeats)

"""How long ``conedea --help`` and a bad argument take, against Python doing nothing.

Runs each command in a fresh process several times, side by side with ``python -c pass``, and
prints the medians and the difference (the time conedea adds). Usage:
``python tests/benchmarks/bench_cli_startup.py [REPEATS]``. Quote the figures with the machine's load.
"""

from __future__ import annotations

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
    ["-m", "conedea", "thd", "--drive", "saw"],
]


def main(repeats: int = 7) -> None:
    times = {tuple(c): [] for c in COMMANDS}
    for _ in range(repeats):  # interleaved, so that a change in the machine's load hits all alike
        for c in COMMANDS:
            t = time.perf_counter()
            subprocess.run([sys.executable, *c], capture_output=True)
            times[tuple(c)].append(time.perf_counter() - t)
    base = statistics.median(times[("-c", "pass")])
    print(f"median of {repeats} runs; python -c pass: {base:.3f} s")
    for c in COMMANDS[1:]:
        m = statistics.median(times[tuple(c)])
        print(f"{' '.join(c[1:]):40s} {m:6.3f} s  (+{m - base:.3f} s over python)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)

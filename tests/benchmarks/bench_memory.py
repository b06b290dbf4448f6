"""Peak memory of ``conedea play`` and ``conedea simulate`` against the duration (issue 13: flat).

Each run is a fresh process; its own peak resident set (``ru_maxrss``) is printed for inputs of
increasing length, and the growth over the shortest. ``simulate`` records the disc motion and the
pressure (CSV, WAV and ``timeseries.png``, a min-max envelope of the streamed rows); ``play`` writes
its WAV and, with ``--plot``, its figure. Usage:
``python tests/benchmarks/bench_memory.py [SECONDS ...]`` (default 5 20 80 at 8 kHz).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.io import wavfile

RATE = 8000


#: runs conedea in this process and prints its own peak resident set [kB] last on stderr
PROBE = ("import resource, runpy, sys\n"
         "sys.argv = ['conedea'] + sys.argv[1:]\n"
         "code = 0\n"
         "try:\n    runpy.run_module('conedea', run_name='__main__')\nexcept SystemExit as e:\n    code = e.code\n"
         "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\n"
         "sys.exit(code)\n")


def peak_mb(argv: list[str], cwd: Path) -> float:
    run = subprocess.run([sys.executable, "-c", PROBE, *argv], cwd=cwd, capture_output=True, text=True)
    last = run.stderr.strip().splitlines()[-1]
    if not last.isdigit() or run.returncode != 0:  # a failed run's peak is no figure of the run
        raise SystemExit(f"conedea {' '.join(argv)} failed (status {run.returncode}):\n{run.stderr}")
    return int(last) / 1024.0  # kB -> MB (Linux)


def main(durations: list[float]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        print("peak resident memory [MB] of each run (its own process)")
        first = None
        for k, seconds in enumerate([0.1] + list(durations)):  # first a warm-up (builds the FMUs), not shown
            n = int(seconds * RATE)
            wavfile.write(folder / "in.wav", RATE, (0.3 * np.sin(2 * np.pi * 440 * np.arange(n) / RATE) * 32767)
                          .astype(np.int16))
            play = peak_mb(["play", "in.wav", "out.wav"], folder)
            play_plot = peak_mb(["play", "in.wav", "out.wav", "--plot", "play.png"], folder)
            (folder / "scene.toml").write_text(
                '[driver]\nkind = "sine"\nbias = 1500.0\namplitude = 600.0\nfrequency = 400.0\n'
                f'[results]\nwant = ["disc_motion", "pressure"]\n[simulation]\nduration = {seconds}\n'
                f"sample_rate = {RATE}.0\n")
            sim = peak_mb(["simulate", "scene.toml", "--out", "out"], folder)
            if k == 0:
                continue
            first = first or (play, play_plot, sim)
            print(f"{seconds:8.1f} s of sound ({n:8d} steps): play {play:6.1f} MB ({play - first[0]:+5.1f}), "
                  f"play --plot {play_plot:6.1f} MB ({play_plot - first[1]:+5.1f}), "
                  f"simulate {sim:6.1f} MB ({sim - first[2]:+5.1f})", flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("seconds", type=float, nargs="*", default=[5.0, 20.0, 80.0],
                        help="durations of sound [s] (default 5 20 80)")
    main(parser.parse_args().seconds)

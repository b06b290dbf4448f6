"""Two checkouts' benchmark scripts side by side: runs ``bench_system.py`` and/or ``bench_thd.py`` of an
old and a new checkout alternately (old, new, old, new, ...), each in its own interpreter (its own venv,
``PYTHONPATH`` of its own ``fmu_src`` and ``system``, its own cache folder, so each builds and caches its
own FMUs and numba code), and prints the median of every figure over the runs and the ratio new / old.

    python tests/benchmarks/bench_side_by_side.py --old /work/wt/old --old-python /venvs/old/bin/python \
        --new . --new-python /venvs/new/bin/python [--bench system thd] [--rounds 5]

Each run of a script is one sample (the scripts are called with ``--repeats 1``, their own medians
then being of one run): alternating whole runs makes a drift of a shared machine hit both alike. A
figure is every number of the scripts' timing lines (us/step, ms, s), matched by its line's label, so
the two checkouts' scripts must print the same lines (they do since issue 5; issue 11 changed only
their imports). Ratios > 1: the new checkout is slower.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
from pathlib import Path

#: per benchmark: the script's extra arguments, and the figures (label regex -> value regex) to compare
FIGURES = {
    "system": (["--repeats", "1"], [
        (r"n = +(\d+): real-time factor", None),  # the current n
        (r"^\s+(separate|fused|in-process|in-process fused)\s+[\d.]+ \(\s*([\d.]+) us/step\)", "us/step"),
    ]),
    "thd": (["--repeats", "1"], [
        (r"^(sine|sqrt)\s+(\d+) Hz: periodic\s+([\d.]+) ms.*co-simulation\s+([\d.]+) s", "thd"),
        (r"^Fig. 7 sweep.*: ([\d.]+) s", "sweep"),
    ]),
}


def parse(bench: str, text: str) -> dict[str, float]:
    """The figures of one run's output: ``{label: value}``."""
    out, n = {}, "?"
    for line in text.splitlines():
        if bench == "system":
            m = re.search(FIGURES["system"][1][0][0], line)
            if m:
                n = m.group(1)
                continue
            m = re.search(FIGURES["system"][1][1][0], line)
            if m:
                out[f"n = {n} {m.group(1)} [us/step]"] = float(m.group(2))
        else:
            m = re.search(FIGURES["thd"][1][0][0], line)
            if m:
                out[f"{m.group(1)} {m.group(2)} Hz periodic [ms]"] = float(m.group(3))
                out[f"{m.group(1)} {m.group(2)} Hz co-simulation [s]"] = float(m.group(4))
            m = re.search(FIGURES["thd"][1][1][0], line)
            if m:
                out["Fig. 7 sweep [s]"] = float(m.group(1))
    return out


def run_one(tree: Path, python: str, bench: str, cache: Path) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=f"{tree / 'fmu_src'}:{tree / 'system'}", XDG_CACHE_HOME=str(cache),
               NUMBA_CACHE_DIR=str(cache / "numba"))
    env.pop("CONEDEA_FMU_DIR", None)
    script = tree / "tests" / "benchmarks" / f"bench_{bench}.py"
    run = subprocess.run([python, str(script), *FIGURES[bench][0]], cwd=tree, env=env, capture_output=True,
                         text=True)
    if run.returncode != 0:
        raise SystemExit(f"{script} failed:\n{run.stderr[-2000:]}")
    figures = parse(bench, run.stdout)
    if not figures:
        raise SystemExit(f"{script} printed no figure:\n{run.stdout}")
    return figures


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--old", type=Path, required=True, help="the old checkout")
    ap.add_argument("--old-python", required=True, help="an interpreter with the old checkout's dependencies")
    ap.add_argument("--new", type=Path, default=Path("."), help="the new checkout (default: here)")
    ap.add_argument("--new-python", required=True)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/conedea-side-by-side"),
                    help="parent of the two cache folders (old/, new/)")
    ap.add_argument("--bench", nargs="+", choices=sorted(FIGURES), default=["system", "thd"])
    ap.add_argument("--rounds", type=int, default=5, help="runs of each checkout's script, alternating")
    args = ap.parse_args()
    trees = {"old": (args.old.resolve(), args.old_python), "new": (args.new.resolve(), args.new_python)}
    for bench in args.bench:
        for label, (tree, python) in trees.items():  # warm-up: FMU builds and numba caches
            run_one(tree, python, bench, args.cache / label)
        samples = {"old": [], "new": []}
        for r in range(args.rounds):
            for label in (("old", "new") if r % 2 == 0 else ("new", "old")):
                tree, python = trees[label]
                samples[label].append(run_one(tree, python, bench, args.cache / label))
            print(f"[{bench}] round {r + 1}/{args.rounds} done", flush=True)
        print(f"bench_{bench}: medians of {args.rounds} alternating runs of each checkout; ratio new / old")
        for key in samples["old"][0]:
            old = statistics.median(s[key] for s in samples["old"])
            new = statistics.median(s[key] for s in samples["new"])
            print(f"    {key:38s} old {old:9.2f}  new {new:9.2f}  ratio {new / old:5.3f}")


if __name__ == "__main__":
    main()

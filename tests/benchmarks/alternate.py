"""Shared by the option benchmarks (bench_air_time.py, bench_rc_line.py): the step cost of two
integrators, one with the option off and one with it on, timed in alternation (not collected by pytest)."""

from __future__ import annotations

import statistics


def off_on_step_costs(its, runners, runs: int, steps: int) -> dict:
    """``runners[i](steps)`` returns the time of one step of ``its[i]`` [us]; medians of ``runs``
    alternating runs after a warm-up, and the Newton iterations, Jacobians and internal steps
    (accepted and rejected) per step of each."""
    for run in runners:
        run(300)  # warm-up (compiles on the first run only)
    before = [it.state.stats.copy() for it in its]
    times = ([], [])
    for _ in range(runs):
        for i, run in enumerate(runners):
            times[i].append(run(steps))
    med = [statistics.median(t) for t in times]
    per = [(it.state.stats - b) / (runs * steps) for it, b in zip(its, before)]
    return {"off_us": med[0], "on_us": med[1], "ratio": med[1] / med[0], "newton": [p[2] for p in per],
            "jacobians": [p[3] for p in per], "steps": [p[0] + p[1] for p in per]}


if __name__ == "__main__":  # a helper module, nothing to run: --help says so
    import argparse

    argparse.ArgumentParser(description=__doc__ + " Run bench_air_time.py or bench_rc_line.py.").parse_args()
    print(__doc__)

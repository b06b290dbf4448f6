"""``conedea paper``: every result of the paper for one speaker, as a report (the main job)."""

from __future__ import annotations

import argparse

from conedea.cli.common import command, worker_count


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="results", help="folder of the figures, data and report (default results/)")
    p.add_argument("--quick", action="store_true", help="coarser sweeps: the whole report in well under a minute")
    p.add_argument("--workers", type=worker_count, default=None, help="parallel processes (default: every core)")
    p.add_argument("--only", default=None, help="comma-separated figures (fig2,fig3,fig4,fig5,fig6,fig7,sound)")


def _text(res) -> str:
    lines = []
    for f in res["figures"]:
        checked = [s for s in f["statements"] if s["holds"] is not None]
        held = sum(1 for s in checked if s["holds"])
        state = f"FAILED: {f['error']}" if f["error"] else f"{held}/{len(checked)} statements hold"
        lines.append(f"{f['key']:6s} {f['seconds']:6.1f} s  {state}")
        for s in f["statements"]:
            if s["holds"] is not None and not s["holds"]:  # a NumPy False is not `False`
                lines.append(f"         does not hold: {s['claim']} (we get {s['ours']})")
    lines.append(f"report: {res['out']}/report.md and report.html ({res['seconds']:.1f} s)")
    return "\n".join(lines)


@command("paper", "every result of the paper's Sect. 4 for the speaker, with a report", _args, _text, plots=False)
def run(args, params):
    from conedea.report.paper import FIGURES, run_paper

    only = [s.strip() for s in args.only.split(",")] if args.only else None
    if only:
        known = {f.__name__ for f in FIGURES}
        bad = [s for s in only if s not in known]
        if bad:
            from conedea.cli.common import UsageError

            raise UsageError(f"--only: unknown figure(s) {', '.join(bad)} (choose from {', '.join(sorted(known))})")
    res = run_paper(params, args.out, args.quick, args.workers, progress=not args.json, only=only)
    # a figure that failed makes the command fail (exit 1), after the report of the others is written
    res["exit_status"] = 1 if any(f["error"] for f in res["figures"]) else 0
    return res

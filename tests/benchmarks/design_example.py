"""The worked example of docs/design.md, from measurement to fitted model to improved design, run
with the very commands the page shows; prints what the page quotes and draws its figures.

Run:  python tests/benchmarks/design_example.py [--out docs]

The "prototype" is synthetic (no measurement ships with conedea): Table 1 with a 12 % thicker
membrane and a 20 % softer spring, its SPL at V0 = 1.5 kV, Va = 200 V and 1 m with 0.3 dB of noise,
written as a REW text export.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from conedea.design.fit import model_level
from conedea.design.measurement import write_rew
from conedea_plant import default_parameters


def conedea(*args: str) -> dict:
    cmd = [sys.executable, "-m", "conedea", *args, "--json"]
    print("$ conedea " + " ".join(shlex.quote(a) for a in args))
    run = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(run.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs", help="folder of the figures (default docs)")
    args = ap.parse_args()
    out = Path(args.out)
    p = default_parameters()
    proto = p.replace(t0=p.t0 * 1.12, k_e=p.k_e * 0.8)
    f = np.geomspace(40, 3000, 150)
    level, phase = model_level(proto, "spl", f, 1500.0, 200.0)
    with tempfile.TemporaryDirectory() as tmp:
        meas = Path(tmp) / "prototype_rew.txt"
        write_rew(meas, f, level + np.random.default_rng(4).normal(0, 0.3, f.size), np.degrees(phase),
                  "synthetic prototype: Table 1 with t0 x 1.12, k_e x 0.8, 0.3 dB noise")
        fitted = Path(tmp) / "fitted.toml"
        r = conedea("fit", str(meas), "--vary", "t0,k_e", "--out", str(fitted), "--plot", str(out / "design_fit.png"))
        for k in ("t0", "k_e"):
            lo, hi = r["confidence_intervals_95"][k]
            print(f"  {k}: fitted {r['parameters'][k]:.5g} ± {r['standard_errors'][k]:.2g} (95 %: {lo:.5g} .. {hi:.5g}), "
                  f"prototype {getattr(proto, k):.5g}")
        print(f"  rms residual {r['residual_rms_db']:.3f} dB")
        s = conedea("sensitivity", "--params", str(fitted), "--quantity", "spl", "--wrt", "t0,lambda_p,k_e,M_e",
                    "--fmin", "100", "--fmax", "3000", "--plot", str(out / "design_sensitivity.png"))
        for k, d in s["sensitivities"].items():
            print(f"  dSPL/d ln {k}: median over 100-3000 Hz {np.median(d):+.2f} dB")
        d = conedea("design", "--params", str(fitted), "--objective", "flat-spl", "--vary", "k_e,M_e",
                    "--fmin", "150", "--fmax", "3000", "--out", str(Path(tmp) / "design.toml"),
                    "--plot", str(out / "design_flat.png"))
        print(f"  SPL standard deviation over 150-3000 Hz: {d['objective_before']:.2f} -> {d['objective_after']:.2f} dB; "
              + ", ".join(f"{k} {d['parameters_before'][k]:.4g} -> {v:.4g}" for k, v in d["parameters_after"].items())
              + f"; active: {', '.join(d['active_constraints']) or 'none'}")
        st = conedea("study", "--params", str(Path(tmp) / "design.toml"), "--samples", "200", "--vary",
                     "t0=5%,lambda_p=2%", "--quantity", "spl", "--fmin", "100", "--fmax", "3000", "--points", "40",
                     "--seed", "1", "--plot", str(out / "design_study.png"))
        spread = np.array(st["statistics"]["p95"]) - np.array(st["statistics"]["p5"])
        print(f"  {st['succeeded']} of {st['samples']} samples: the 5-95 % band is {np.median(spread):.1f} dB wide "
              f"(median over frequency), {spread.max():.1f} dB at most (at {st['frequencies_hz'][int(spread.argmax())]:.0f} Hz)")


if __name__ == "__main__":
    main()

"""Intermodulation (IEC 60268-5 modulation distortion) under the two-tone drive: the periodic solver
against the co-simulation at the points of tests/test_imd.py and the IEC-style default of `conedea
imd`, the small-amplitude orders of d2 and d3, and the time of each (the machine may be shared:
compare the columns of one run, not runs).

Run:  python tests/benchmarks/imd_agreement.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from conedea.analysis.intermodulation import imd_cosim, imd_periodic
from conedea.cosim.speaker import fmu_directory
from conedea_plant import default_parameters


def timed(f, *args, **kwargs):
    t = time.perf_counter()
    out = f(*args, **kwargs)
    return out, time.perf_counter() - t


def main() -> None:
    p = default_parameters()
    folder = fmu_directory(p.n)
    print(f"n = {p.n}, V0 = 1500 V, ratio 4:1")
    print(" f1 [Hz]  f2 [Hz]  Va [V]   IMD periodic   IMD cosim   rel. diff  P(f2) rel. diff  t_periodic [s]  t_cosim [s]")
    for f1, f2, va in ((400.0, 1000.0, 300.0), (250.0, 2125.0, 300.0), (250.0, 2125.0, 600.0)):
        a, ta = timed(imd_periodic, p, 1500.0, va, f1, f2)
        b, tb = timed(imd_cosim, p, 1500.0, va, f1, f2, fmu_dir=folder)
        print(f"{f1:8g} {f2:8g} {va:7g}   {a.imd:12.6f}  {b.imd:10.6f}  {b.imd / a.imd - 1:+10.2e}"
              f"  {b.tones_pa['f2'] / a.tones_pa['f2'] - 1:+15.2e}  {ta:14.2f}  {tb:11.2f}")
    print("small amplitude, f1 = 400 Hz, f2 = 1000 Hz: log2 slopes of d2 (expected 1) and d3 (expected 2)")
    prev = None
    for va in (10.0, 20.0, 40.0):
        r = imd_periodic(p, 1500.0, va, 400.0, 1000.0)
        if prev is not None:
            print(f"  {prev.amplitude_V:g} -> {va:g} V: d2 {np.log2(r.d2 / prev.d2):.5f}   d3 {np.log2(r.d3 / prev.d3):.5f}")
        prev = r


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    main()

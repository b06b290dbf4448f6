"""Every Real output of the separate DEA and radiator FMUs of one source tree over 2000 steps, saved
for a comparison between two versions of the code (not collected by pytest).

    python tests/benchmarks/chain_outputs.py TREE OUT.npy [R_sq]

``TREE`` is a checkout of conedea (a ``git worktree add --detach`` of the other version); its FMUs
are built with n = 5 into a temporary folder and stepped by hand at 48 kHz, Gauss-Seidel as
``conedea.speaker`` does (the radiator first, fed the DEA's outputs at ``t_k``, then the DEA), with
``V = 1.5 kV + 600 V sin(2 pi 1 kHz t)`` (``R_sq`` [ohm/sq]: with the electrodes' RC line). The rows
(the DEA's outputs, then ``p``) go to ``OUT.npy``; compare two with
``numpy.array_equal(a.view(np.int64), b.view(np.int64))``. Run each tree in its own process, with
its own ``XDG_CACHE_HOME`` and ``NUMBA_CACHE_DIR``.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

H = 1.0 / 48000.0
STEPS = 2000  # > 256: the radiator's history is full and compacted on the way


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tree", help="a checkout of conedea")
    parser.add_argument("out", help="the .npy file of the rows")
    parser.add_argument("R_sq", nargs="?", help="the electrodes' sheet resistance [ohm/sq] (default: none)")
    parser.parse_args()
    tree = Path(sys.argv[1]).resolve()
    sys.path[:0] = [str(tree), str(tree / "tests"), str(tree / "fmu_src"), str(tree / "system")]
    import build_fmu
    from conftest import Slave

    paths = {p.stem: p for p in build_fmu.build(elements=5, out=Path(tempfile.mkdtemp()))}
    start = {"R_sq": float(sys.argv[3])} if len(sys.argv) > 3 else {}
    dea = Slave(paths["ConeDEADynamics"], {"V": 1500.0, **start}, instance_name="dea")
    rad = Slave(paths["ConeDEARadiator"], {}, instance_name="rad")
    outputs = [v.name for v in dea.md.modelVariables if v.type == "Real" and v.causality == "output"]
    inputs = [v.name for v in rad.md.modelVariables if v.type == "Real" and v.causality == "input"]
    rows = []
    for k in range(STEPS):
        y = dict(zip(outputs, dea.get(outputs)))
        rad.set({name: y[name] for name in inputs})
        rad.step(H)
        dea.set({"V": 1500.0 + 600.0 * math.sin(2 * math.pi * 1000.0 * (k + 1) * H)})
        dea.step(H)
        rows.append(dea.get(outputs) + rad.get(["p"]))
    np.save(sys.argv[2], np.array(rows))
    print(f"{tree}: {len(rows)} steps, p at the end {rows[-1][-1]!r} Pa")


if __name__ == "__main__":
    main()

#!/usr/bin/env python
"""Build every conedea FMU into one folder: ``python build_fmu.py [--elements N] [--out DIR]``.

The DEA dynamics and radiator FMUs of one build share the number of elements ``N``; the drivers do
not depend on it. The work is done by :mod:`conedea.cosim.package` (also ``conedea build-fmus`` once the
package is installed); this script runs it from the clone's own sources.
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE / "system"), str(HERE / "fmu_src")]  # this clone's sources come first

from conedea.cosim.fmu_build import build  # noqa: E402,F401  (build is used by the tests)
from conedea.cosim.package import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())

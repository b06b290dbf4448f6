"""The shipped set of FMUs: every FMU of a build and ``ConeDEASpeaker.ssp`` beside them.

``python build_fmu.py [--elements N] [--out DIR]`` in a clone, ``conedea build-fmus`` or
``python -m conedea.cosim.package`` where the package is installed.
"""

from __future__ import annotations

import json
import sys
import zipfile
from pathlib import Path

from conedea_plant import default_parameters

from conedea.cosim.fmu_build import build, parse_arguments
from conedea.cosim.speaker import speaker_system
from conedea.cosim.ssp import pack_ssp


def pack_speaker_ssp(folder: Path | str) -> Path:
    """``ConeDEASpeaker.ssp`` in ``folder``: the sine driver, DEA and radiator FMUs of the build,
    wired and parametrised (Table 1, V0 = 1.5 kV, Va = 600 V, 400 Hz) in an SSP 1.0 archive."""
    folder = Path(folder)
    n = json.loads(zipfile.ZipFile(folder / "ConeDEADynamics.fmu").read("resources/conedea_fmu_build.json"))["elements"]
    system = speaker_system(default_parameters().replace(n=n), "sine", {"V0": 1500.0, "Va": 600.0, "f": 400.0},
                            fmu_dir=folder)
    return pack_ssp(system, folder / "ConeDEASpeaker.ssp", stop_time=0.1)


def main(argv: list[str] | None = None) -> int:
    args = parse_arguments(argv, "Build every conedea FMU and pack ConeDEASpeaker.ssp")
    for path in build(args.elements, args.out):
        print(path)
    print(pack_speaker_ssp(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

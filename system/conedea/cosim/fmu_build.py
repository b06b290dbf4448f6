"""Build every conedea FMU into one folder: ``python build_fmu.py [--elements N] [--out DIR]`` in a
clone, or ``conedea build-fmus`` / ``python -m conedea.cosim.package`` where the package is installed (those
also pack the SSP, :mod:`conedea.cosim.package`); ``python -m conedea.cosim.fmu_build`` builds the FMUs alone.

The DEA dynamics, radiator and fused speaker FMUs of one build share the number of elements ``N`` (it fixes their
variable lists); the driver FMUs do not depend on it. Each FMU bundles the physics core
(``fmu_src/conedea_plant``), the shared slave support (``fmu_src/conedea_fmu_common.py``) and a build
configuration (``conedea_fmu_build.json``: N, the core's version and content hash). The importing
Python needs numpy, scipy and numba.

The FMUs are made deterministic and ``fmpy validate``-clean by rewriting each archive after
pythonfmu has built it: entries sorted with a fixed time stamp; in ``modelDescription.xml`` the
generation date dropped, the GUID derived from the archive's content, and the unit that each
slave writes at the end of a variable's description (``"... [Pa]"``) declared as the variable's
``unit`` and under ``UnitDefinitions``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from conedea.io import atomic_path, locked

def _sources() -> tuple[Path, Path]:
    """The slave scripts' folder and the physics core: a source tree's ``fmu_src`` if this module
    sits in one (``<clone>/system/conedea/cosim``), else the installed packages (the wheel installs
    ``fmu_src``'s scripts as ``conedea_fmu_slaves``)."""
    clone = Path(__file__).resolve().parents[3]
    if (clone / "fmu_src" / "conedea_dea_fmu.py").is_file():
        return clone / "fmu_src", clone / "fmu_src" / "conedea_plant"
    import importlib.util

    import conedea_plant

    spec = importlib.util.find_spec("conedea_fmu_slaves")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("the FMU slave scripts are not installed (package conedea_fmu_slaves)")
    return Path(list(spec.submodule_search_locations)[0]), Path(conedea_plant.__file__).resolve().parent


FMU_SRC, CORE_DIR = _sources()
COMMON = FMU_SRC / "conedea_fmu_common.py"
DEFAULT_OUT = Path("build") / "fmu"

#: slave script -> whether it depends on the number of elements
SLAVES = {
    "conedea_dea_fmu.py": True,
    "conedea_radiator_fmu.py": True,
    "conedea_speaker_fmu.py": True,
    "conedea_driver_sine_fmu.py": False,
    "conedea_driver_sqrtsine_fmu.py": False,
    "conedea_driver_sweep_fmu.py": False,
    "conedea_driver_wav_fmu.py": False,
}
FIXED_DATE = (1980, 1, 1, 0, 0, 0)


def _fix_model_description(xml: bytes, payload_digest: str) -> bytes:
    root = ET.fromstring(xml)
    root.attrib.pop("generationDateAndTime", None)
    root.set("guid", "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "conedea:" + payload_digest)) + "}")
    variables = root.find("ModelVariables")
    # units: pythonfmu cannot declare them; the slaves end each description with "[unit]"
    units = set()
    for v in variables:
        real = v.find("Real")
        text = v.get("description", "")
        if real is not None and text.endswith("]") and " [" in text:
            unit = text[text.rindex(" [") + 2:-1]
            real.set("unit", unit)
            units.add(unit)
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if units:
        definitions = ET.Element("UnitDefinitions")
        for unit in sorted(units):
            ET.SubElement(definitions, "Unit", name=unit)
        position = list(root).index(root.find("CoSimulation")) + 1
        root.insert(position, definitions)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _rewrite(fmu: Path) -> None:
    with zipfile.ZipFile(fmu) as zin:
        entries = {name: zin.read(name) for name in zin.namelist() if not name.endswith("/")}
    payload = hashlib.sha256()
    for name in sorted(entries):
        if name != "modelDescription.xml":
            payload.update(name.encode() + b"\0" + entries[name] + b"\0")
    md = entries["modelDescription.xml"]
    # the GUID must not depend on the old GUID nor the date: hash the description without them
    probe = ET.fromstring(md)
    probe.attrib.pop("guid", None)
    probe.attrib.pop("generationDateAndTime", None)
    payload.update(ET.tostring(probe))
    entries["modelDescription.xml"] = _fix_model_description(md, payload.hexdigest())
    with atomic_path(fmu) as tmp, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zout:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=FIXED_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            zout.writestr(info, entries[name])


def build(elements: int = 5, out: Path | str = DEFAULT_OUT, quiet: bool = True) -> list[Path]:
    """Build every FMU into ``out``; returns their paths.

    Each FMU is built in a private folder and moved into ``out`` atomically, under a lock on
    ``out``: two builds into one folder take turns instead of racing over the same files.
    """
    sys.path.insert(0, str(FMU_SRC))
    if elements < 1:
        raise SystemExit(f"--elements {elements}: the number of elements must be >= 1")
    out = Path(out)
    with locked(out, what="another FMU build"):
        return _build_locked(elements, out, quiet)


def _build_locked(elements: int, out: Path, quiet: bool) -> list[Path]:
    import logging

    from pythonfmu import FmuBuilder

    from conedea_fmu_common import core_hash

    version = _core_version()
    config = {"elements": int(elements), "core_version": version, "core_hash": core_hash(CORE_DIR)}
    if quiet:
        logging.getLogger("pythonfmu").setLevel(logging.WARNING)
    built = []
    with tempfile.TemporaryDirectory(prefix="conedea_build_") as tmp, \
            tempfile.TemporaryDirectory(prefix=".conedea_build_", dir=out) as staging:
        cfg = Path(tmp) / "conedea_fmu_build.json"
        cfg.write_text(json.dumps(config, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        # a clean copy of the core without caches, so that the archive holds sources only
        core = Path(tmp) / "conedea_plant"
        shutil.copytree(CORE_DIR, core, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
        for script in SLAVES:
            fmu = Path(FmuBuilder.build_FMU(FMU_SRC / script, dest=staging, project_files=[core, COMMON, cfg],
                                            canGetAndSetFMUstate=True, needsExecutionTool=True))
            _rewrite(fmu)
            os.replace(fmu, out / fmu.name)
            built.append(out / fmu.name)
    return built


def _core_version() -> str:
    for line in (CORE_DIR / "__init__.py").read_text(encoding="utf-8").splitlines():
        if line.startswith("__version__"):
            return line.split("=", 1)[1].strip().strip("\"'")
    raise SystemExit("no __version__ in conedea_plant/__init__.py")


def main(argv: list[str] | None = None) -> int:
    """Build the FMUs only (no SSP): what :func:`conedea.cosim.speaker.fmu_directory` runs in a subprocess."""
    parser = argparse.ArgumentParser(description="Build the conedea FMUs (without the SSP)")
    parser.add_argument("--elements", type=int, default=5, help="number of membrane elements (default 5)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default build/fmu)")
    args = parser.parse_args(argv)
    for path in build(args.elements, args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The loudspeaker as a system of FMUs: a driver, the DEA dynamics and (if the pressure is wanted)
the radiator, wired for the generic master, or the driver and the fused speaker FMU (DEA and radiator
in one block, fidelity option ``fmus = "fused"``); and where the FMUs of a given ``n`` come from.

Wiring (every name is an FMU variable of the build):

    order (Gauss-Seidel): radiator, driver, dea
    driver.V -> dea.V
    dea.{a_n, S, r_mid, z_mid}[k] -> radiator.{a_n, S, r_mid, z_mid}[k],  k = 1..n
    dea.z_disc -> radiator.z_disc,  dea.v_disc -> radiator.v_disc

Parameters travel as start values named like the parameter set's entries (docs/model.md): the DEA
takes every entry but ``n`` (fixed at build time), the radiator ``h_r``, ``rho0``, ``c0`` and ``r_i``.

FMUs are found in ``$CONEDEA_FMU_DIR/n{N}`` or else built on first use into a cache folder keyed by
the number of elements and the content hash of the core, the slave scripts and the FMI front (a
build takes seconds, in a subprocess so that the building does not import the slave modules into
this process).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

from conedea_plant import ConedeaError, Parameters
from conedea_plant.drives import drive_class
from conedea_plant.electrodes import has_resistance
from conedea_plant.integrator import METHOD_CODES
from conedea_plant.options import DEFAULT, OptionError, Options
from conedea_plant.parameters import SPEC_BY_NAME

from conedea.cosim import fmu_build
from conedea.cosim.master import ComponentSpec, Connection, SystemSpec
from conedea.io import user_cache_folder

DEA, RADIATOR, SPEAKER = "ConeDEADynamics", "ConeDEARadiator", "ConeDEASpeaker"
#: every FMU model a build makes (``fmu_build.SLAVES`` and a driver per drive with a driver FMU)
FMU_MODELS = (DEA, RADIATOR, SPEAKER, *fmu_build.driver_models().values())
ELEMENT_SIGNALS = ("a_n", "S", "r_mid", "z_mid")
#: integrator name -> the DEA FMU's Integer parameter "method" (1 + its index in the core's list)
INTEGRATOR_METHODS = dict(METHOD_CODES)  # the DEA FMU's fixed code of each integrator


class FmuUnavailable(ConedeaError, RuntimeError):
    """The FMUs could not be found or built."""


def _core_hash() -> str:
    sys.path.insert(0, str(fmu_build.FMU_SRC))
    try:
        from conedea_fmu_core import core_hash
    finally:
        sys.path.remove(str(fmu_build.FMU_SRC))
    return core_hash(fmu_build.CORE_DIR)


def _build_hash() -> str:
    """The key of a cached build: the core's hash and the slave scripts' and the FMI front's sources
    (a changed slave or front is built again, not taken from the cache)."""
    import hashlib

    from conedea.cosim.fmu_binary import FRONT_SOURCE

    digest = hashlib.sha256(_core_hash().encode())
    for path in sorted(fmu_build.FMU_SRC.glob("*.py")) + [FRONT_SOURCE]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _build_config(fmu: Path) -> dict:
    with zipfile.ZipFile(fmu) as zf:
        return json.loads(zf.read("resources/conedea_fmu_build.json"))


def fmu_directory(elements: int) -> Path:
    """A folder with every FMU built for ``elements``; built if need be."""
    base = os.environ.get("CONEDEA_FMU_DIR")
    if base:
        folder = Path(base) / f"n{elements}"
    else:
        folder = user_cache_folder("fmu", f"n{elements}-{_build_hash()[:12]}")
    wanted = [folder / f"{m}.fmu" for m in FMU_MODELS]
    if all(p.is_file() for p in wanted) and _build_config(folder / f"{DEA}.fmu")["elements"] == elements:
        return folder
    folder.mkdir(parents=True, exist_ok=True)
    # a separate process: building imports the slave scripts, which must not linger in this one
    run = subprocess.run([sys.executable, "-m", "conedea.cosim.fmu_build", "--elements", str(elements), "--out", str(folder)],
                         capture_output=True, text=True)
    if run.returncode != 0 or not all(p.is_file() for p in wanted):
        raise FmuUnavailable(f"building the FMUs for n = {elements} into {folder} failed: {run.stderr.strip()[-500:]}")
    return folder


#: the DEA integrator's settings when the options leave them to this path
DEFAULTS = {"rtol": 1e-4, "h_max": 1e-3}
#: the values of fidelity options the FMUs implement (the others are refused by name)
SUPPORTED = {"dynamics": ("nonlinear",), "radiator": ("retarded", "none")}


def check_options(options: Options) -> None:
    """Refuse, with one line, an option value the speaker's FMUs do not implement."""
    for name, allowed in SUPPORTED.items():
        options.require(name, allowed, "the co-simulation (its FMUs)")
    if options.fmus == "fused" and options.radiator == "none":
        raise OptionError("fmus = 'fused' always includes the radiator; use fmus = 'separate' for the DEA alone")


def speaker_system(params: Parameters, driver: str, driver_settings: dict[str, Any],
                   options: Options = DEFAULT, fmu_dir: Path | None = None) -> SystemSpec:
    """The system driver -> DEA (-> radiator) for the speaker ``params``, as the fidelity ``options``
    choose (:mod:`conedea_plant.options`): ``radiator`` ``"retarded"`` (the radiator FMU) or
    ``"none"`` (the DEA alone), ``disc_radiation``, the receptor angle ``theta`` [deg] (the
    radiator's or speaker's parameter of that name), ``integrator``, ``rtol`` and ``h_max`` of the
    DEA (defaults :data:`DEFAULTS`), ``air_loading`` (the DEA's added mass, its FMU parameter),
    ``elements`` (applied to ``params``).

    ``fmus = "fused"``: driver -> speaker instead, the fused FMU (DEA and radiator in one block,
    component ``"speaker"``; its ``p`` and DEA outputs equal the separate chain's); it always
    computes the pressure, so ``radiator = "none"`` with it is refused.
    """
    model = drive_class(driver, "fmu").fmu_model
    options = options.with_defaults(**DEFAULTS)
    check_options(options)
    radiator = options.radiator == "retarded"
    fused = options.fmus == "fused"
    params = options.apply(params)
    if options.air_loading and has_resistance(params):
        raise OptionError("air_loading with R_sq, R_s > 0: the time domain has the air's added mass or the "
                          "electrodes' RC line, not both together (the linear analysis has both)")
    disc_radiation = options.disc_radiation
    angle = {"theta": float(options.theta)} if options.theta != 0.0 else {}  # 0: the FMUs' default
    folder = Path(fmu_dir) if fmu_dir is not None else fmu_directory(params.n)
    values = {k: float(v) for k, v in params.as_dict().items() if k != "n" and SPEC_BY_NAME[k].fmu}
    # the fidelity parameters the plant FMUs model: breakdown, the electrodes' RC line (the driver's V
    # is then the amplifier's open-circuit voltage behind R_s)
    values.update(E_b=float(params.E_b), R_sq=float(params.R_sq), R_s=float(params.R_s))
    dea_start = {**values, "method": INTEGRATOR_METHODS[options.integrator], "rtol": options.rtol,
                 "h_max": options.h_max, "air_loading": bool(options.air_loading)}
    if fused:
        # one block: the driver first, so that V(t_{k+1}) drives [t_k, t_{k+1}] as in the separate chain
        components = (ComponentSpec("driver", folder / f"{model}.fmu", dict(driver_settings)),
                      ComponentSpec("speaker", folder / f"{SPEAKER}.fmu",
                                    {**dea_start, "disc_radiation": bool(disc_radiation), **angle}))
        return SystemSpec(f"cone_dea_speaker_fused_n{params.n}", components,
                          (Connection(("driver", "V"), ("speaker", "V")),), termination=False)
    components = [
        ComponentSpec("driver", folder / f"{model}.fmu", dict(driver_settings)),
        ComponentSpec("dea", folder / f"{DEA}.fmu", dea_start),
    ]
    connections = [Connection(("driver", "V"), ("dea", "V"))]
    if radiator:
        # The radiator comes first in the (Gauss-Seidel) order: it time-stamps its inputs with the
        # start of the step, so it must read the DEA's outputs of t_k, not those of t_{k+1}; it loses
        # nothing by it, since its pressure at t_{k+1} needs inputs from a sound delay earlier.
        components.insert(0, ComponentSpec("radiator", folder / f"{RADIATOR}.fmu",
                                           {"h_r": params.h_r, "rho0": params.rho0, "c0": params.c0,
                                            "r_i": params.r_i, "disc_radiation": bool(disc_radiation), **angle}))
        for name in ELEMENT_SIGNALS:
            for k in range(1, params.n + 1):
                connections.append(Connection(("dea", f"{name}[{k}]"), ("radiator", f"{name}[{k}]")))
        connections += [Connection(("dea", "z_disc"), ("radiator", "z_disc")),
                        Connection(("dea", "v_disc"), ("radiator", "v_disc"))]
    return SystemSpec(f"cone_dea_speaker_n{params.n}", tuple(components), tuple(connections), termination=False)

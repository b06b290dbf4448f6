"""Build the C FMUs of ``typed_blocks.c`` (TypedSource, TypedSink) into a folder, for the master's tests.

Each FMU is the shared library compiled from the one C file (``-DSINK`` for the sink) and a model
description written here; ``build(dest)`` returns their paths, or raises ``FileNotFoundError`` when
there is no C compiler.
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

PHASE = """  <TypeDefinitions>
    <SimpleType name="Phase">
      <Enumeration>
        <Item name="red" value="1"/>
        <Item name="green" value="2"/>
        <Item name="blue" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
"""

# (name, value reference, causality, variability, element); outputs first among the unknowns
SOURCE = [
    ("y", 0, "output", "continuous", '<Real/>'),
    ("count", 1, "output", "discrete", '<Integer/>'),
    ("odd", 2, "output", "discrete", '<Boolean/>'),
    ("label", 3, "output", "discrete", '<String/>'),
    ("phase", 4, "output", "discrete", '<Enumeration declaredType="Phase"/>'),
    ("terminate_at", 10, "parameter", "fixed", '<Integer start="0"/>'),
    ("discard_at", 11, "parameter", "fixed", '<Integer start="0"/>'),
]
SINK = [
    ("u", 0, "input", "continuous", '<Real start="0"/>'),
    ("n", 1, "input", "discrete", '<Integer start="0"/>'),
    ("b", 2, "input", "discrete", '<Boolean start="false"/>'),
    ("s", 3, "input", "discrete", '<String start=""/>'),
    ("e", 4, "input", "discrete", '<Enumeration declaredType="Phase" start="1"/>'),
    ("m", 11, "input", "discrete", '<Integer start="0"/>'),
    ("u_sum", 5, "output", "continuous", '<Real/>'),
    ("n_sum", 6, "output", "discrete", '<Integer/>'),
    ("b_count", 7, "output", "discrete", '<Integer/>'),
    ("s_echo", 8, "output", "discrete", '<String/>'),
    ("e_echo", 9, "output", "discrete", '<Enumeration declaredType="Phase"/>'),
    ("b_not", 10, "output", "discrete", '<Boolean/>'),
    ("m_echo", 12, "output", "discrete", '<Integer/>'),
]
#: the sink's feed-through outputs and the input each depends on
SINK_FEEDTHROUGH = {"s_echo": "s", "e_echo": "e", "b_not": "b", "m_echo": "m"}


#: the enumeration of the "TypedSinkTwoPhases" variant (the sink's binary): without blue
TWO_PHASES = PHASE.replace('        <Item name="blue" value="3"/>\n', "")


def model_description(name: str, variables: list[tuple], types: str = PHASE) -> str:
    rows, outputs = [], []
    index = {v[0]: i for i, v in enumerate(variables, start=1)}
    for i, (var, vr, causality, variability, element) in enumerate(variables, start=1):
        initial = ' initial="calculated"' if causality == "output" else ""
        rows.append(f'    <ScalarVariable name="{var}" valueReference="{vr}" causality="{causality}" '
                    f'variability="{variability}"{initial}>\n      {element}\n    </ScalarVariable>')
        if causality == "output":
            dep = SINK_FEEDTHROUGH.get(var) if name == "TypedSink" else None
            outputs.append(f'      <Unknown index="{i}" dependencies="{index[dep] if dep else ""}"/>')
    unknowns = "\n".join(outputs)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{{conedea-test-{name}}}"
  generationTool="conedea tests/fmus/typed_blocks.py" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true"/>
{types}  <DefaultExperiment startTime="0" stopTime="1"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{unknowns}
    </Outputs>
    <InitialUnknowns>
{unknowns}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build(dest: Path) -> dict[str, Path]:
    """Compile and pack TypedSource.fmu and TypedSink.fmu into ``dest`` (and TypedSinkTwoPhases.fmu,
    the sink whose enumeration Phase has no item 3)."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise FileNotFoundError("no C compiler (gcc or cc) to build the test FMUs")
    dest = Path(dest)
    out = {}
    for name, variables, flags in (("TypedSource", SOURCE, []), ("TypedSink", SINK, ["-DSINK"])):
        lib = dest / f"{name}.so"
        subprocess.run([cc, "-O1", "-shared", "-fPIC", "-fvisibility=hidden", "-Wall", "-Werror", *flags,
                        "-o", str(lib), str(HERE / "typed_blocks.c")], check=True)
        fmu = dest / f"{name}.fmu"
        with zipfile.ZipFile(fmu, "w") as z:
            z.writestr("modelDescription.xml", model_description(name, variables))
            z.write(lib, f"binaries/linux64/{name}.so")
        out[name] = fmu
    narrow = dest / "TypedSinkTwoPhases.fmu"
    with zipfile.ZipFile(narrow, "w") as z:
        z.writestr("modelDescription.xml", model_description("TypedSink", SINK, TWO_PHASES))
        z.write(dest / "TypedSink.so", "binaries/linux64/TypedSink.so")
    out["TypedSinkTwoPhases"] = narrow
    return out

"""A parameter set as a complete TOML parameter file (what fit and design write with --out)."""

from __future__ import annotations


def parameters_toml(params, header: str) -> str:
    """A complete parameter file (every entry of the parameter table, SI units) that
    :func:`conedea_plant.load_parameters` reads back to the same set."""
    from conedea_plant.parameters import SPECS

    lines = [f"# {line}" for line in header.splitlines()] + [""]
    for spec in SPECS:
        value = getattr(params, spec.name)
        text = str(int(value)) if spec.name == "n" else repr(float(value))
        lines.append(f'{spec.name} = {{ value = {text}, unit = "{spec.unit}" }}')
    return "\n".join(lines) + "\n"

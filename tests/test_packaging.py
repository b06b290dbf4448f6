"""The wheel carries every subpackage: pyproject's explicit package list against the source tree
(an editable install finds a missing subpackage anyway; `pip install .`, as CI does, would not)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    listed = set(config["packages"])
    roots = {(ROOT / folder).resolve() for folder in config["package-dir"].values()}
    for top, folder in config["package-dir"].items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base)
            if any(root == init.parent.resolve() or root in init.parent.resolve().parents
                   for root in roots - {base.resolve()}):
                continue  # a package of its own mapping (conedea_plant inside the slaves' folder)
            name = ".".join((top, *rel.parts))
            assert name in listed, f"{name} ({init.parent}) is not in pyproject's [tool.setuptools] packages"


def test_no_module_over_600_lines_and_no_function_over_80():
    """The project's size limits (docs/architecture.md, "Size limits"): a module that outgrows them is split."""
    import ast

    too_long = []
    for folder in ("fmu_src", "system"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            source = path.read_text(encoding="utf-8")
            lines = source.count("\n")
            if lines > 600:
                too_long.append(f"{path.relative_to(ROOT)}: {lines} lines")
            for node in ast.walk(ast.parse(source)):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    length = node.end_lineno - node.lineno + 1
                    if length > 80:
                        too_long.append(f"{path.relative_to(ROOT)}: {node.name} has {length} lines")
    assert not too_long, "; ".join(too_long)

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

"""Which physics core a conedea FMU slave uses, and where its Python packages come from.

Bundled into each FMU next to the slave scripts (``resources/``). No physics here.
Which ``conedea_plant`` a slave uses
------------------------------------
Every FMU bundles the physics core in ``resources/conedea_plant`` and records its content hash in
``resources/conedea_fmu_build.json``. numba caches compiled kernels keyed by the source folder, and an
FMU is extracted into a new temporary folder at every load, so kernels imported from ``resources/``
compile again each time (seconds). The slave therefore prefers an importable ``conedea_plant`` at a
stable path whose sources are *identical* to the bundled ones (same hash), and falls back to the
bundled copy otherwise:

1. a ``conedea_plant`` already imported in the process: used if its hash matches; if it differs
   (another version), the bundled copy is imported under a private alias so that both coexist;
2. else an installed one (found on ``sys.path`` without ``resources/``): used if its hash matches;
3. else the bundled copy, imported as ``conedea_plant``.

The bundled copy is imported from a copy of it at a stable path, ``$XDG_CACHE_HOME/conedea/core/<hash>``
(``~/.cache``; else ``conedea-core-<uid>`` in the temporary directory, made 0700; a folder that is
not the user's own is passed over; made once per core, checked against the hash at every load, made
again if it differs), so that numba's cache of its kernels
outlives the extraction folder: the first load compiles them (about a minute for the DEA FMU), later
loads of any FMU with that core read them back (``tests/benchmarks/bench_fmu_load.py``). Where no such
folder can be written, the extracted ``resources/conedea_plant`` itself is imported, as before.

Thread safety: the core is imported once per process, under a lock (numba's own import is not
thread-safe: two instances created in two threads at once failed with ``module 'numba' has no
attribute 'core'``).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
import os
import shutil
import site
import stat
import sys
import tempfile
import threading
from pathlib import Path

CONFIG = "conedea_fmu_build.json"


def _add_build_site_packages() -> None:
    """Append the site-packages the FMU was built with (``site_packages`` in the build configuration)
    to ``sys.path``, after the host's own: a host that is not a Python process then finds numpy,
    scipy, numba and pythonfmu without PYTHONPATH on the machine the FMU was built on. A host that
    imports all four already is left alone."""
    if all(importlib.util.find_spec(name) is not None for name in ("numpy", "scipy", "numba", "pythonfmu")):
        return
    try:
        folders = json.loads((Path(__file__).resolve().parent / CONFIG).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    for folder in folders.get("site_packages", []):
        if folder not in sys.path and Path(folder).is_dir():
            site.addsitedir(folder)  # also reads its .pth files (an editable install's finder)


_add_build_site_packages()

CORE = "conedea_plant"
_CORES: dict[str, object] = {}
_LOCK = threading.Lock()


def core_hash(package_dir: str | Path) -> str:
    """SHA-256 over the core's sources and data (relative paths and contents, sorted)."""
    root = Path(package_dir)
    digest = hashlib.sha256()
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in (".py", ".toml")
                   and "__pycache__" not in p.parts)
    for f in files:
        digest.update(f.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(f.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def read_config(resources: str | Path) -> dict:
    return json.loads((Path(resources) / CONFIG).read_text(encoding="utf-8"))


def _package_dir(module) -> Path | None:
    file = getattr(module, "__file__", None)
    return Path(file).resolve().parent if file else None


def _matches(module, expected: str) -> bool:
    folder = _package_dir(module)
    return folder is not None and core_hash(folder) == expected


def _import_alias(bundled: Path, alias: str):
    if alias in sys.modules:
        return sys.modules[alias]
    spec = importlib.util.spec_from_file_location(alias, bundled / "__init__.py",
                                                  submodule_search_locations=[str(bundled)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[alias] = module
    spec.loader.exec_module(module)
    return module


def _owned(folder: Path) -> bool:
    st = folder.lstat()
    return stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid()


def stable_copy(bundled: Path, expected: str, roots: list[Path] | None = None) -> Path:
    """A copy of the bundled core at a path that outlives the FMU's extraction folder (the module
    docstring): the first of ``roots`` (default: the user's cache, then the temporary directory)
    where ``<root>/<expected>/conedea_plant`` holds a core of hash ``expected`` or can be made to;
    ``bundled`` itself if none can."""
    if roots is None:
        cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        roots = [cache / "conedea" / "core", Path(tempfile.gettempdir()) / f"conedea-core-{os.getuid()}"]
    for root in roots:
        target = root / expected / CORE
        try:
            if target.is_dir() and _owned(root) and core_hash(target) == expected:
                return target
            root.mkdir(mode=0o700, parents=True, exist_ok=True)
            if not _owned(root):  # (a folder or link planted by another user)
                continue
            staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=root))
            shutil.copytree(bundled, staging / CORE, ignore=shutil.ignore_patterns("__pycache__"))
            if core_hash(staging / CORE) != expected:
                raise OSError("the bundled core does not match its recorded hash")
            if target.parent.exists():
                if target.is_dir() and core_hash(target) == expected:  # made by another process meanwhile
                    shutil.rmtree(staging, ignore_errors=True)
                    return target
                shutil.rmtree(target.parent, ignore_errors=True)  # a damaged copy: replaced
            try:
                os.rename(staging, target.parent)  # atomic: another process sees all of it or none
            except OSError:  # another process made it first
                shutil.rmtree(staging, ignore_errors=True)
            if target.is_dir() and core_hash(target) == expected:
                return target
        except OSError:
            continue
    return bundled


def load_core(resources: str | Path):
    """The ``conedea_plant`` module to use (see the module docstring); returns ``(module, origin)``.
    Imported once per process, under a lock."""
    with _LOCK:
        return _load_core(resources)


def _load_core(resources: str | Path):
    resources = Path(resources).resolve()
    config = read_config(resources)
    expected = config["core_hash"]
    if expected in _CORES:
        return _CORES[expected]
    bundled = resources / CORE
    result = None
    if CORE in sys.modules:
        module = sys.modules[CORE]
        if _matches(module, expected):
            result = (module, f"the imported {_package_dir(module)}")
        else:
            result = (_import_alias(stable_copy(bundled, expected), f"{CORE}_{expected[:12]}"),
                      "the bundled copy (the imported conedea_plant differs)")
    else:
        saved = list(sys.path)
        sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != resources]
        try:
            module = importlib.import_module(CORE)
            if _matches(module, expected):
                result = (module, f"the installed {_package_dir(module)}")
        except Exception:  # absent or broken: the bundled copy it is
            pass
        finally:
            sys.path[:] = saved
        if result is None:
            bundled = stable_copy(bundled, expected)
            for name in [m for m in sys.modules if m == CORE or m.startswith(CORE + ".")]:
                del sys.modules[name]
            importlib.invalidate_caches()
            sys.path.insert(0, str(bundled.parent))
            try:
                module = importlib.import_module(CORE)
            finally:
                sys.path.remove(str(bundled.parent))
            result = (module, "the bundled copy" + ("" if bundled.parent == resources else f" at {bundled}"))
    _CORES[expected] = result
    return result


def submodule(core, name: str):
    """``core.name`` (works for the aliased copy too)."""
    return importlib.import_module(f"{core.__name__}.{name}")

"""conedea_plant.compiled_cache: numba's cached kernels are deleted when any source of the core
changed since they were compiled, kept otherwise; the cache places are numba's own."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conedea_plant import compiled_cache as cc


def _core(tmp_path: Path) -> Path:
    root = tmp_path / "core"
    (root / "sub" / "__pycache__").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "__init__.py").write_text("")
    (root / "a.py").write_text("x = 1\n")
    (root / "sub" / "__init__.py").write_text("")
    (root / "sub" / "b.py").write_text("y = 2\n")
    return root


def _caches(folder: Path) -> list[str]:
    for name in ("k.f-1.py311.nbi", "k.f-1.py311.1.nbc", "a.cpython-311.pyc"):
        (folder / name).write_bytes(b"0")
    return sorted(p.name for p in folder.iterdir())


def test_caches_go_when_a_source_changes_and_stay_otherwise(tmp_path):
    root = _core(tmp_path)
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    _caches(root / "__pycache__")
    assert cc.check(root, env) == 2  # no stamp yet: unknown origin, deleted
    assert sorted(p.name for p in (root / "__pycache__").iterdir()) == ["a.cpython-311.pyc", cc.STAMP]
    _caches(root / "__pycache__")
    _caches(root / "sub" / "__pycache__")
    assert cc.check(root, env) == 0  # both folders are stamped current: what numba writes since stays
    (root / "sub" / "b.py").write_text("y = 3\n")  # one source elsewhere changes: every cache goes
    _caches(root / "sub" / "__pycache__")
    assert cc.check(root, env) == 4
    assert not any(p.suffix in (".nbi", ".nbc") for p in root.rglob("*"))
    assert cc.check(root, env) == 0
    assert (root / "a.py").read_text() == "x = 1\n"  # sources and .pyc untouched
    assert (root / "__pycache__" / "a.cpython-311.pyc").exists()


def test_numba_cache_dir_and_user_wide_places_are_numbas(tmp_path):
    """The places equal what numba's own locators compute for a file of the folder."""
    from numba.core import caching

    root = _core(tmp_path)
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "nb"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    places = cc.cache_folders(root, env)
    sub = caching._CacheLocator.get_suitable_cache_subpath(str(root / "a.py"))
    assert places == [root / "__pycache__", tmp_path / "nb" / sub, tmp_path / "xdg" / "numba" / sub]
    for place in places[1:]:
        place.mkdir(parents=True)
        _caches(place)
    assert cc.check(root, env) == 4
    assert cc.check(root, env) == 0


def test_a_cache_folder_that_cannot_be_changed_is_left_alone(tmp_path, monkeypatch):
    """A folder whose files cannot be deleted (read-only, another owner): no error, no stamp."""
    root = _core(tmp_path)
    _caches(root / "__pycache__")

    def refuse(self, missing_ok=False):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "unlink", refuse)
    assert cc.check(root, {"XDG_CACHE_HOME": str(tmp_path / "xdg")}) == 0
    assert not (root / "__pycache__" / cc.STAMP).exists()
    assert (root / "__pycache__" / "k.f-1.py311.nbi").exists()


def test_the_core_is_checked_at_import_and_is_current():
    """Importing conedea_plant ran the check: every existing cache folder of the core records the hash
    of its sources."""
    import conedea_plant

    root = Path(conedea_plant.__file__).resolve().parent
    places = [p for p in cc.cache_folders(root) if p.is_dir() and os.access(p, os.W_OK)]
    if not places:
        pytest.skip("no writable cache folder of the core here")
    digest = cc.sources_hash(root)
    assert [(p / cc.STAMP).read_text() for p in places] == [digest] * len(places)
    assert cc.check(root) == 0


def test_the_place_numba_writes_to_is_stamped_before_it_exists(tmp_path):
    """Kernels that numba writes after the check into a folder it made are not stale at the next
    check: NUMBA_CACHE_DIR's place when set, else __pycache__ (the user-wide one only as a fallback)."""
    root = _core(tmp_path)
    (root / "__pycache__").rmdir()
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "nb"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    assert cc.check(root, env) == 0
    in_tree, nb, user = cc.cache_folders(root, env)
    assert (nb / cc.STAMP).is_file() and not in_tree.exists() and not user.exists()
    _caches(nb)  # numba compiles into it
    assert cc.check(root, env) == 0
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    assert cc.check(root, env) == 0
    assert (in_tree / cc.STAMP).is_file() and not cc.cache_folders(root, env)[-1].exists()

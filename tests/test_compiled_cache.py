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


def test_a_cache_place_that_cannot_even_be_looked_at_is_left_alone():
    """CI's case: HOME is root's 0700 folder and the process runs as another user (here nobody, via
    setpriv, when the tests run as root): the user-wide place cannot be stat'ed (PermissionError, not
    False, from Path.is_dir). The check raises nothing; where no place can be written (as nobody: the
    tree is root's too), numba is pointed at the user's own temporary folder, so that the core's kernels
    (cache=True) can be defined, which numba would otherwise refuse ("no locator available")."""
    import shutil
    import subprocess
    import sys
    import tempfile

    from conftest import unprivileged

    prefix, why_not = unprivileged()
    if why_not:
        pytest.skip(why_not)
    base = Path(tempfile.mkdtemp(prefix="conedea-cache-"))
    try:
        base.chmod(0o755)
        root = _core(base)
        for d in (root, root / "sub", root / "__pycache__", root / "sub" / "__pycache__"):
            d.chmod(0o755)
        home, tmp = base / "home", base / "tmp"
        (home / ".cache" / "numba").mkdir(parents=True)
        tmp.mkdir()
        tmp.chmod(0o1777)
        home.chmod(0o700 if prefix else 0o000)  # as nobody, root's 0700 stops; as a user, 000 stops the owner
        probe = ("import os, sys\nfrom conedea_plant import compiled_cache as cc\n"
                 "env = {'XDG_CACHE_HOME': sys.argv[2]}\n"
                 "print(cc.check(sys.argv[1], env, fallback=False), env.get('NUMBA_CACHE_DIR'))\n"
                 "from conedea_plant import fused, statics\n"  # kernels defined with cache=True
                 "import numba\nprint(numba.config.CACHE_DIR == os.environ.get('NUMBA_CACHE_DIR', ''))\n")
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
        env.update(HOME=str(home), TMPDIR=str(tmp))
        run = subprocess.run(prefix + [sys.executable, "-c", probe, str(root), str(home / ".cache")],
                             capture_output=True, text=True, timeout=300, env=env)
        assert (run.returncode, run.stdout.splitlines()[:1]) == (0, ["0 None"]), run.stderr
        assert run.stdout.splitlines()[1:] == ["True"], run.stderr
        assert (root / "__pycache__" / cc.STAMP).exists() != bool(prefix)  # nobody cannot write the tree
        if prefix:  # nobody's own folder took the core's stamps
            own = tmp / "conedea-numba-65534"
            assert own.stat().st_mode & 0o777 == 0o700
            assert any((p / cc.STAMP).is_file() for p in own.iterdir())
    finally:
        os.chmod(base / "home", 0o700)
        shutil.rmtree(base, ignore_errors=True)


def test_the_private_temporary_folder_is_the_users_own(tmp_path, monkeypatch):
    """The fallback folder is made 0700; one that is not a folder (a symlink planted by another user
    included) is refused."""
    monkeypatch.setattr(cc.tempfile, "gettempdir", lambda: str(tmp_path))
    own = cc.private_temp_folder()
    assert own == tmp_path / f"conedea-numba-{os.getuid()}" and own.stat().st_mode & 0o777 == 0o700
    own.rmdir()
    (tmp_path / "elsewhere").mkdir()
    own.symlink_to(tmp_path / "elsewhere")
    assert cc.private_temp_folder() is None

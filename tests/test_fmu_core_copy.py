"""conedea_fmu_core.stable_copy: an FMU's bundled core is imported from a copy at a stable path, so
that numba's cache of its kernels outlives the folder the FMU is extracted to (one compile per core
version, not per load); the copy is checked against the recorded hash at every load."""

from __future__ import annotations

import os

from conedea_fmu_slaves import conedea_fmu_core as fc


def _bundled(tmp_path):
    core = tmp_path / "resources" / fc.CORE
    (core / "drives").mkdir(parents=True)
    (core / "__init__.py").write_text("x = 1\n")
    (core / "drives" / "__init__.py").write_text("y = 2\n")
    (core / "table.toml").write_text("a = 1\n")
    (core / "__pycache__").mkdir()
    (core / "__pycache__" / "k.nbi").write_bytes(b"kernels of the extraction folder")
    return core, fc.core_hash(core)


def test_the_copy_is_made_once_and_reused(tmp_path):
    core, digest = _bundled(tmp_path)
    root = tmp_path / "cache"
    first = fc.stable_copy(core, digest, [root])
    assert first == root / digest / fc.CORE and fc.core_hash(first) == digest
    assert not (first / "__pycache__").exists()  # the extraction's caches are not carried over
    stamp = (first / "__init__.py").stat().st_mtime_ns
    (first / "__pycache__").mkdir()
    (first / "__pycache__" / "k.nbi").write_bytes(b"numba's cache")  # what numba writes there stays
    other = tmp_path / "other" / "resources" / fc.CORE  # another extraction of the same FMU
    other.parent.mkdir(parents=True)
    os.rename(core, other)
    assert fc.stable_copy(other, digest, [root]) == first
    assert (first / "__init__.py").stat().st_mtime_ns == stamp  # not copied again
    assert (first / "__pycache__" / "k.nbi").read_bytes() == b"numba's cache"
    assert [p.name for p in root.iterdir()] == [digest]  # no staging folder left behind


def test_a_damaged_copy_is_made_again(tmp_path):
    core, digest = _bundled(tmp_path)
    root = tmp_path / "cache"
    copy = fc.stable_copy(core, digest, [root])
    (copy / "__init__.py").write_text("x = 'tampered'\n")
    assert fc.stable_copy(core, digest, [root]) == copy
    assert (copy / "__init__.py").read_text() == "x = 1\n"


def test_an_unwritable_place_falls_back_to_the_next_then_to_the_bundled_copy(tmp_path):
    core, digest = _bundled(tmp_path)
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    second = tmp_path / "tmp"
    assert fc.stable_copy(core, digest, [blocked / "cache", second]) == second / digest / fc.CORE
    assert fc.stable_copy(core, digest, [blocked / "cache"]) == core


def test_a_bundled_core_that_does_not_match_its_hash_is_not_copied(tmp_path):
    core, digest = _bundled(tmp_path)
    (core / "__init__.py").write_text("x = 2\n")
    assert fc.stable_copy(core, digest, [tmp_path / "cache"]) == core
    assert not (tmp_path / "cache" / digest).exists()


def test_the_default_place_is_the_users_cache(tmp_path, monkeypatch):
    core, digest = _bundled(tmp_path)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert fc.stable_copy(core, digest) == tmp_path / "xdg" / "conedea" / "core" / digest / fc.CORE


def test_a_place_that_is_not_the_users_own_folder_is_passed_over(tmp_path):
    """A symlink where the place should be (planted by another user in the temporary directory) is not
    followed: the copy goes to the next place."""
    core, digest = _bundled(tmp_path)
    (tmp_path / "elsewhere").mkdir()
    planted = tmp_path / "planted"
    planted.symlink_to(tmp_path / "elsewhere")
    assert fc.stable_copy(core, digest, [planted, tmp_path / "next"]) == tmp_path / "next" / digest / fc.CORE
    assert list((tmp_path / "elsewhere").iterdir()) == []

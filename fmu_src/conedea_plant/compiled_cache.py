r"""numba's cached kernels kept consistent with the sources of the whole core.

numba keys a cached kernel on the contents of the one file that defines it, but the core's kernels
compile kernels of other modules into themselves (``fused_native`` -> ``fused`` -> ``integrator`` ->
``dynamics`` -> ``kernels``): after a change to ``integrator.py`` alone (an upgrade, a ``git pull``),
the cached kernels of ``fused.py`` would go on running the old integrator, or fail (a reshape of a
state whose layout changed), and nothing would say so. So :func:`check` (run when the core is
imported, before any kernel is compiled or loaded) compares the content hash of the core's sources
with the one recorded in each place numba may cache them; where it differs (or none is recorded),
every cached kernel there is deleted, so that numba compiles them again, and the new hash recorded.

The places, as numba 0.68's cache locators choose them for a source folder ``d`` (``conedea_plant``
and each subpackage): ``d/__pycache__``; ``$NUMBA_CACHE_DIR/<name of d>_<SHA-1 of d's absolute
path>`` if that is set; the same under the user-wide ``$XDG_CACHE_HOME/numba`` (``~/.cache/numba``),
which numba uses when ``d`` cannot be written. A place that cannot be read or written is left alone;
the place numba will write to is stamped even before it exists. Where no place can be written (a
read-only install run by a user whose home cannot be written, or is another user's 0700 folder), numba
would refuse to compile (``RuntimeError: cannot cache function ...: no locator available``): the
check then points ``NUMBA_CACHE_DIR`` (and ``numba.config.CACHE_DIR``) at a folder of the user's own in
the temporary directory, ``conedea-numba-<uid>`` (made 0700, refused if it is not the user's).
Cost: one hash over the core's ``.py`` files (about 0.4 MB, a millisecond) per process.
"""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
from pathlib import Path

#: the file in each cache folder that records the hash of the sources its kernels were compiled from
STAMP = "conedea_core.sha256"
CACHE_SUFFIXES = (".nbi", ".nbc")


def sources_hash(root: Path) -> str:
    """SHA-256 over the relative paths and contents of every ``.py`` file below ``root``."""
    digest = hashlib.sha256()
    for f in sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts):
        digest.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return digest.hexdigest()


def cache_folders(source_dir: Path, environ=os.environ) -> list[Path]:
    """Where numba may cache the kernels of the modules in ``source_dir`` (the module docstring)."""
    d = os.path.abspath(source_dir)
    sub = f"{os.path.basename(d)}_{hashlib.sha1(d.encode()).hexdigest()}"
    places = [Path(d) / "__pycache__"]
    if environ.get("NUMBA_CACHE_DIR"):
        places.append(Path(environ["NUMBA_CACHE_DIR"]) / sub)
    places.append(Path(environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache"))) / "numba" / sub)
    return places


def refresh(folder: Path, digest: str, create: bool = False) -> int:
    """Delete the cached kernels in ``folder`` unless its stamp says ``digest``; record it (in a
    folder made first if ``create``). Returns how many files were deleted (0 also when the folder
    does not exist or cannot be changed)."""
    stamp = folder / STAMP
    try:
        if stamp.read_text(encoding="ascii") == digest:
            return 0
    except OSError:
        pass
    if create:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            return 0
    deleted = 0
    try:
        if not folder.is_dir():  # (raises, not False, where a parent cannot be searched: a 0700 HOME)
            return 0
        for f in folder.iterdir():
            if f.suffix in CACHE_SUFFIXES:
                f.unlink(missing_ok=True)
                deleted += 1
        tmp = folder / f".{STAMP}.{os.getpid()}"
        tmp.write_text(digest, encoding="ascii")
        os.replace(tmp, stamp)
    except OSError:
        return 0  # left alone (numba itself then falls back to another place or compiles in memory)
    return deleted


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except OSError:
        return False


def check(root: Path | None = None, environ=os.environ, fallback: bool = True) -> int:
    """:func:`refresh` every cache folder of the core's source folders; returns the files deleted.
    With ``fallback``, where no place can be written, ``environ["NUMBA_CACHE_DIR"]`` is set to
    :func:`private_temp_folder` (module docstring)."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    try:
        digest = sources_hash(root)
    except OSError:
        return 0
    try:
        folders = [root] + sorted(p for p in root.iterdir() if p.is_dir() and (p / "__init__.py").is_file())
    except OSError:
        return 0
    deleted, placed = _check(folders, digest, environ)
    if not placed and fallback:
        own = private_temp_folder()
        if own is not None:
            environ["NUMBA_CACHE_DIR"] = str(own)
            if environ is os.environ:
                import numba

                numba.config.CACHE_DIR = str(own)
            more, placed = _check(folders, digest, environ)
            deleted += more
    return deleted


def private_temp_folder(what: str = "numba") -> Path | None:
    """``conedea-<what>-<uid>`` in the temporary directory, made 0700; None if it cannot be made or
    is not a folder of this user's that the user can write."""
    path = Path(tempfile.gettempdir()) / f"conedea-{what}-{os.getuid()}"
    try:
        path.mkdir(mode=0o700, exist_ok=True)
        st = path.lstat()
    except OSError:
        return None
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or not os.access(path, os.W_OK | os.X_OK):
        return None
    return path


def _check(folders: list[Path], digest: str, environ) -> tuple[int, bool]:
    """Refresh every place of every folder; returns the files deleted and whether every folder had a
    place for numba to write to."""
    deleted, placed = 0, True
    for d in folders:
        places = cache_folders(d, environ)
        # the place numba will write to is stamped even before it exists (else its first kernels,
        # written after this check, would count as stale at the next import): $NUMBA_CACHE_DIR's if
        # set, else __pycache__ if it can be made, else the user-wide one
        first = [places[1]] if environ.get("NUMBA_CACHE_DIR") else [places[0], places[-1]]
        made = False
        for place in places:
            wanted = place in first and not made
            deleted += refresh(place, digest, create=wanted)
            made = made or (wanted and _is_file(place / STAMP) and os.access(place, os.W_OK | os.X_OK))
        placed = placed and made
    return deleted, placed

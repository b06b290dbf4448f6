"""Output files: written atomically, never over an input, locked where two runs may share a folder.

Every file conedea writes goes through this module:

- :func:`atomic_path` yields a temporary path in the target's folder (same file system, same suffix
  so that writers that infer the format from the name still do); when the block ends normally the
  temporary file replaces the target with :func:`os.replace` (atomic on POSIX), otherwise it is
  removed. A run that fails (disk full, an error, SIGINT) therefore never leaves a damaged file in
  place of a good one. :func:`atomic_open`, :func:`write_text` and :func:`write_bytes` are the
  same for file objects.
- :class:`AtomicFile` is the streaming form (a CSV or WAV written during a long run):
  :meth:`AtomicFile.commit` publishes what was written so far, :meth:`AtomicFile.discard` drops it.
- :func:`check_not_input` refuses an output that is one of the inputs (``play x.wav x.wav``);
  :func:`check_writable` refuses up front an output file that cannot be written.
- :func:`plain` and :func:`dumps` make strict JSON (NaN and +-inf become ``null``).
- :func:`locked` holds an exclusive :func:`fcntl.flock` on a lock file, so that two runs into one
  folder (``thd-sweep --out``, ``build-fmus --out``) take turns instead of racing.

An :class:`OSError` (read-only file system, no permission, disk full) becomes an
:class:`OutputError` of one line naming the file.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import stat
import tempfile
from pathlib import Path
from typing import IO, Any, Iterator

from conedea_plant import ConedeaError


class OutputError(ConedeaError, OSError):
    """A result could not be written."""


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def output_error(path: str | Path, exc: OSError, what: str = "") -> OutputError:
    """One line: which file could not be written and why."""
    return OutputError(f"cannot write {what + ' ' if what else ''}{path}: {_why(exc)}")


def ensure_folder(folder: str | Path) -> Path:
    """Create ``folder`` (and its parents) or fail with one line; check that it is writable."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output folder {folder}: {_why(exc)}") from None
    if not folder.is_dir():
        raise OutputError(f"the output folder {folder} is not a folder")
    _probe(folder, f"cannot write into the output folder {folder}")
    return folder


def _probe(folder: Path, prefix: str) -> None:
    """Create and remove a file in ``folder``: the true reason it cannot be written (no permission,
    a read-only file system, no space for an inode) rather than :func:`os.access`'s guess, which
    says yes to root whatever the permissions and no on a read-only mount for the wrong reason."""
    try:
        fd, name = tempfile.mkstemp(prefix=".conedea-probe.", dir=folder)
    except OSError as exc:
        raise OutputError(f"{prefix}: {_why(exc)}") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(name)


def _not_a_file(path: str | Path) -> str | None:
    """Why ``path`` cannot be an output file, or None: a folder (or a name ending in a slash), or a
    device, pipe or socket, which the atomic rename would replace by a regular file (``play x.wav
    /dev/null`` as root would put a WAV file in place of /dev/null)."""
    if str(path).endswith(("/", os.sep)):
        return "the name ends in a slash (a folder), not a file name"
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None  # no file there yet (or none that can be stat'ed: the write says why)
    if stat.S_ISDIR(mode):
        return "it is a folder"
    if not stat.S_ISREG(mode):
        kind = ("a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a named pipe" if stat.S_ISFIFO(mode)
                else "a socket" if stat.S_ISSOCK(mode) else "not a regular file")
        return f"it is {kind}, not a regular file (outputs are written whole to a new file and renamed into place)"
    return None


def check_writable(path: str | Path, what: str = "") -> Path:
    """Refuse, before any work, an output file ``path`` whose folder does not exist or cannot be
    written, or that is not a regular file (one line naming the path and why); nothing is left
    behind."""
    why = _not_a_file(path)
    path = Path(path)
    folder = path.parent
    if why:
        raise OutputError(f"cannot write {what + ' ' if what else ''}{path}: {why}")
    if not folder.is_dir():
        raise OutputError(f"cannot write {what + ' ' if what else ''}{path}: the folder {folder} does not exist")
    _probe(folder, f"cannot write {what + ' ' if what else ''}{path}")
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: the permissions of a new file (mkstemp makes its files private; a result is not)
_MODE = 0o666 & ~_umask()


def _temporary(path: Path) -> Path:
    fd, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    try:
        os.fchmod(fd, _MODE)
    finally:
        os.close(fd)
    return Path(name)


class AtomicFile:
    """A temporary file beside ``path`` that becomes ``path`` on :meth:`commit`.

    ``AtomicFile(path, "w")`` opens it for text (UTF-8), ``"wb"`` for bytes; ``mode=None`` only
    reserves the temporary path (for a library that writes to a path itself).
    """

    def __init__(self, path: str | Path, mode: str | None = "w", what: str = ""):
        self.path = Path(path)
        self.what = what
        why = _not_a_file(path)
        if why:
            raise OutputError(f"cannot write {what + ' ' if what else ''}{self.path}: {why}")
        try:
            self.temporary = _temporary(self.path)
        except OSError as exc:
            raise output_error(self.path, exc, what) from None
        self.file: IO | None = None
        if mode is not None:
            try:
                self.file = open(self.temporary, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": ""}))
            except OSError as exc:
                self.discard()
                raise output_error(self.path, exc, what) from None

    def commit(self) -> Path:
        """Close and publish the file (atomically replacing any file at ``path``)."""
        try:
            if self.file is not None and not self.file.closed:
                self.file.flush()
                os.fsync(self.file.fileno())
                self.file.close()
            os.replace(self.temporary, self.path)
        except OSError as exc:
            self.discard()
            raise output_error(self.path, exc, self.what) from None
        return self.path

    def discard(self) -> None:
        """Drop the temporary file; ``path`` keeps whatever it held before."""
        if self.file is not None and not self.file.closed:
            with contextlib.suppress(OSError):
                self.file.close()
        with contextlib.suppress(OSError):
            os.unlink(self.temporary)


@contextlib.contextmanager
def atomic_path(path: str | Path, what: str = "") -> Iterator[Path]:
    """``with atomic_path(p) as tmp: library.write(tmp)``: ``p`` is replaced only if the block ends
    normally. An OSError inside the block becomes an :class:`OutputError` naming ``p``."""
    f = AtomicFile(path, None, what)
    try:
        yield f.temporary
    except OSError as exc:
        f.discard()
        if isinstance(exc, ConedeaError):
            raise
        raise output_error(path, exc, what) from None
    except BaseException:
        f.discard()
        raise
    f.commit()


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", what: str = "") -> Iterator[IO]:
    """``with atomic_open(p) as f: f.write(...)``: the same for a file object (UTF-8 text or bytes)."""
    f = AtomicFile(path, mode, what)
    try:
        yield f.file
    except OSError as exc:
        f.discard()
        if isinstance(exc, ConedeaError):
            raise
        raise output_error(path, exc, what) from None
    except BaseException:
        f.discard()
        raise
    f.commit()


def write_text(path: str | Path, text: str, what: str = "") -> Path:
    with atomic_open(path, "w", what) as f:
        f.write(text)
    return Path(path)


def write_bytes(path: str | Path, data: bytes, what: str = "") -> Path:
    with atomic_open(path, "wb", what) as f:
        f.write(data)
    return Path(path)


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether ``a`` and ``b`` name one file (links and relative paths included)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


def file_identity(path: str | Path) -> tuple[int, int] | None:
    """(inode, modification time) of ``path``, None if there is none: a file published by a rename
    since (:class:`AtomicFile`) has another."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns


def check_not_input(output: str | Path, *inputs: str | Path) -> None:
    """Refuse to write ``output`` over one of the ``inputs``."""
    for source in inputs:
        if source is not None and same_file(output, source):
            raise OutputError(f"the output {output} is the input {source}: choose another output file")


def check_outputs_not_inputs(outputs, inputs) -> None:
    """:func:`check_not_input` for each of ``outputs``; entries of ``inputs`` that are no path
    (None, a label such as "the scene") are skipped."""
    paths = [p for p in inputs if isinstance(p, (str, Path)) and os.path.isfile(p)]
    for output in outputs:
        check_not_input(output, *paths)


@contextlib.contextmanager
def locked(folder: str | Path, name: str = ".conedea.lock", wait: bool = True,
           what: str = "another conedea run") -> Iterator[Path]:
    """An exclusive lock on ``folder/name`` for the block (released when the process ends, too).

    ``wait=False`` refuses at once with one line if another process holds it.
    """
    import fcntl

    folder = ensure_folder(folder)
    lock = folder / name
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise output_error(lock, exc, "the lock file") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except OSError as exc:
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise OutputError(f"{what} is writing into {folder} (it holds {lock}); wait for it or choose "
                                  "another output folder") from None
            raise output_error(lock, exc, "the lock file") from None
        yield lock
    finally:
        os.close(fd)


def user_cache_folder(*parts: str) -> Path:
    """``$XDG_CACHE_HOME/conedea/<parts>`` (``~/.cache``), made, if it can be made and written; else
    the same under the user's private temporary folder ``conedea-cache-<uid>`` (a HOME that cannot
    be written or read, as for a service user: the FMUs and the master's C loop could not be built at
    all before); else the first, whose failure then names it."""
    from conedea_plant.compiled_cache import private_temp_folder

    home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache").joinpath("conedea", *parts)
    try:
        home.mkdir(parents=True, exist_ok=True)
        if os.access(home, os.W_OK | os.X_OK):
            return home
    except OSError:
        pass
    spare = private_temp_folder("cache")
    return home if spare is None else spare.joinpath(*parts)


def matplotlib_config_place() -> None:
    """Point matplotlib at a writable configuration folder before it is imported: where its own
    (``$MPLCONFIGDIR``, else ``$XDG_CONFIG_HOME/matplotlib``, ``~/.config/matplotlib``) cannot be
    made or written (a service user's HOME, a 0700 HOME of another user), matplotlib warns on three
    lines of stderr at every start; the user's private ``conedea-matplotlib-<uid>`` temporary folder
    is used then instead (as the compiled kernels do, :mod:`conedea_plant.compiled_cache`)."""
    if os.environ.get("MPLCONFIGDIR"):
        return
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    own = os.path.join(base, "matplotlib")
    with contextlib.suppress(OSError):
        os.makedirs(own, exist_ok=True)
    if os.path.isdir(own) and os.access(own, os.W_OK | os.X_OK):
        return
    from conedea_plant.compiled_cache import private_temp_folder

    spare = private_temp_folder("matplotlib")
    if spare is not None:
        os.environ["MPLCONFIGDIR"] = str(spare)


def plain(value: Any) -> Any:
    """``value`` as strict JSON data: NumPy arrays and scalars as lists and numbers, tuples as lists,
    and every non-finite float (NaN, +-inf: e.g. the SPL of a zero pressure, -inf dB) as ``None``
    (JSON ``null``), so that ``json.dumps(plain(x), allow_nan=False)`` never fails nor prints the
    non-JSON ``NaN``/``Infinity``."""
    if hasattr(value, "to_dict") and callable(value.to_dict):
        value = value.to_dict()
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def dumps(value: Any, **kwargs) -> str:
    """Strict JSON text of ``value`` (see :func:`plain`)."""
    return json.dumps(plain(value), allow_nan=False, **kwargs)

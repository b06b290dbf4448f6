"""Output files: atomic writes, never over an input, locks, strict JSON (conedea.io)."""

import json
import multiprocessing
import os
import time

import numpy as np
import pytest

from conedea.io import OutputError, atomic_open, atomic_path, check_not_input, dumps, locked, write_text


def test_a_failed_write_leaves_the_old_file_whole_and_no_temporary(tmp_path):
    target = tmp_path / "result.txt"
    write_text(target, "good")
    with pytest.raises(RuntimeError):
        with atomic_open(target) as f:
            f.write("half of a new")
            raise RuntimeError("disk full, say")
    assert target.read_text() == "good"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.txt"]


def test_a_library_writing_to_a_path_keeps_the_suffix_and_the_file_appears_whole(tmp_path):
    target = tmp_path / "figure.png"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".png" and not target.exists()
        tmp.write_bytes(b"png")
    assert target.read_bytes() == b"png"
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_umask())  # not mkstemp's private 0600


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_an_unwritable_folder_is_one_line():
    """As root (CI), whom permissions do not stop, the write runs as the user nobody."""
    import shutil
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from conftest import unprivileged

    prefix, why_not = unprivileged()
    if why_not:
        pytest.skip(why_not)
    base = Path(tempfile.mkdtemp(prefix="conedea-io-"))
    try:
        base.chmod(0o755)
        folder = base / "ro"
        folder.mkdir()
        folder.chmod(0o555)
        probe = ("import sys\nfrom conedea.io import OutputError, ensure_folder, write_text\n"
                 "for write in (lambda: write_text(sys.argv[1] + '/out.txt', 'x'), lambda: ensure_folder(sys.argv[1]),\n"
                 "              lambda: ensure_folder(sys.argv[1] + '/sub')):\n"
                 "    try:\n        write()\n    except OutputError as exc:\n        print(exc)\n")
        run = subprocess.run(prefix + [sys.executable, "-c", probe, str(folder)], capture_output=True, text=True,
                             timeout=60)
        assert run.stdout.splitlines() == [f"cannot write {folder}/out.txt: Permission denied",
                                           f"cannot write into the output folder {folder}: Permission denied",
                                           f"cannot create the output folder {folder}/sub: Permission denied"], run.stderr
        assert list(folder.iterdir()) == []
    finally:
        shutil.rmtree(base, ignore_errors=True)


def test_an_output_that_is_an_input_is_refused(tmp_path):
    src = tmp_path / "x.wav"
    src.write_bytes(b"RIFF")
    os.symlink(src, tmp_path / "link.wav")
    for output in (src, tmp_path / "." / "x.wav", tmp_path / "link.wav"):
        with pytest.raises(OutputError, match="is the input"):
            check_not_input(output, src)
    check_not_input(tmp_path / "y.wav", src)


def _hold(folder, seconds, started):
    with locked(folder):
        started.set()
        time.sleep(seconds)


def test_a_second_run_into_a_locked_folder_waits_or_is_refused(tmp_path):
    started = multiprocessing.get_context("fork").Event()
    holder = multiprocessing.get_context("fork").Process(target=_hold, args=(tmp_path, 0.6, started))
    holder.start()
    try:
        assert started.wait(10)
        with pytest.raises(OutputError, match="is writing into"):
            with locked(tmp_path, wait=False):
                pass
        t = time.perf_counter()
        with locked(tmp_path):  # waits for the holder
            waited = time.perf_counter() - t
        assert waited > 0.1
    finally:
        holder.join(10)


def test_json_is_strict_non_finite_numbers_become_null():
    data = {"spl_db": np.array([-np.inf, 1.5, np.nan]), "x": float("inf"), "n": np.int64(3), "t": (1.0, 2)}
    text = dumps(data)
    assert json.loads(text) == {"spl_db": [None, 1.5, None], "x": None, "n": 3, "t": [1.0, 2]}
    assert "Infinity" not in text and "NaN" not in text

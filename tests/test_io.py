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


def test_an_unwritable_folder_is_one_line(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        if os.access(folder, os.W_OK):
            pytest.skip("running as a user that ignores permissions")
        with pytest.raises(OutputError, match=r"cannot write .*out.txt: Permission denied"):
            write_text(folder / "out.txt", "x")
    finally:
        folder.chmod(0o700)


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

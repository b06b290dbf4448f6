"""Progress on stderr: a bar on a terminal, plain lines elsewhere, no 'nan s left'."""

import io
import time

from conedea.report.progress import Heartbeat, Progress


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_off_a_terminal_progress_is_plain_lines_and_the_time_left_waits_for_data():
    out = io.StringIO()
    with Progress("sweep", 4, stream=out, enabled=True, first=0.0, interval=0.0) as bar:
        bar.update(0)
        bar.update(1)
        time.sleep(0.01)
        bar.update(2)
    lines = out.getvalue().splitlines()
    assert lines[0] == "sweep: 0 % (0 s elapsed, estimating the time left)"
    assert lines[1] == "sweep: 25 % (0 s elapsed, estimating the time left)"  # one point: no pace yet
    assert lines[2].startswith("sweep: 50 % (") and "s left)" in lines[2]
    assert "\r" not in out.getvalue() and "nan" not in out.getvalue()


def test_the_time_left_is_at_the_pace_of_the_work_not_of_the_start_up(monkeypatch):
    """A sweep whose workers take 12 s to start and then do a point a second: 1 % of 400 points
    done after 12 s is not 'about 1188 s left' but about 396 s (the pace since the first point)."""
    import conedea.report.progress as progress

    clock = [0.0]
    monkeypatch.setattr(progress.time, "perf_counter", lambda: clock[0])
    out = io.StringIO()
    bar = progress.Progress("thd-sweep", 400, stream=out, enabled=True, first=0.0, interval=0.0)
    bar.update(0)
    clock[0] = 12.0
    bar.update(4)
    clock[0] = 16.0
    bar.update(8)
    assert out.getvalue().splitlines()[-1] == "thd-sweep: 2 % (16 s elapsed, about 392 s left)"


def test_a_short_run_off_a_terminal_writes_nothing():
    out = io.StringIO()
    with Progress("play", 1.0, stream=out, enabled=True) as bar:
        bar.fraction(0.5)
        bar.fraction(1.0)
    assert out.getvalue() == ""


def test_on_a_terminal_it_is_a_bar_drawn_in_place():
    out = _Tty()
    with Progress("play", 1.0, stream=out, enabled=True) as bar:
        bar.fraction(0.0)
    text = out.getvalue()
    assert text.startswith("\rplay [") and "estimating the time left" in text and "nan" not in text


def test_a_heartbeat_says_a_silent_step_is_alive(monkeypatch):
    monkeypatch.setenv("CONEDEA_PROGRESS", "1")
    out = io.StringIO()
    with Heartbeat("paper: fig5", stream=out, first=0.05, interval=0.05):
        time.sleep(0.3)
    lines = out.getvalue().splitlines()
    assert lines and all(line.startswith("paper: fig5: running, ") for line in lines)

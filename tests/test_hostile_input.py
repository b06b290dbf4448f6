"""Property-based bad input (issue 13): whatever a parameter file, a ``--set`` value or a scene file
holds, ``conedea`` ends with status 0, or status 2 and one line on stderr; never a traceback; and it
writes nothing outside its output folder.

Hypothesis draws the inputs (few examples, small n, no deadline: the suite stays fast); the
examples cover numbers of every size and sign, non-finite values, huge integers, strings, booleans,
unknown names and bytes that are not UTF-8.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import tempfile
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from conedea.cli import main  # noqa: E402
from conedea_plant.parameters import NAMES  # noqa: E402

SETTINGS = settings(max_examples=12, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.integers(min_value=-(10**25), max_value=10**25),
    st.sampled_from([0, 1, -1, 1e-300, 1e308, -1e308, 5e-324, 2**63, 10**400]),
)
#: the element count stays small: the property is about the answer's form, not about large runs
ELEMENTS = st.integers(min_value=-2, max_value=6)
VALUES = st.one_of(NUMBERS, st.booleans(), st.text(max_size=8))
NAMES_OR_TYPOS = st.one_of(st.sampled_from([n for n in NAMES if n != "n"]), st.sampled_from(["tt0", "base", "k e"]))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.encode("unicode_escape").decode("ascii").replace('"', '\\"') + '"'
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    return str(v)


def _run(folder: Path, *argv) -> tuple[int, str, str]:
    """``conedea argv`` in ``folder``: its status, stdout and stderr. An exception is a traceback."""
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in argv])
            except SystemExit as exc:  # argparse's --help and the like
                code = exc.code
            except BaseException as exc:  # noqa: BLE001 - that is what the property forbids
                pytest.fail(f"conedea {' '.join(map(str, argv))} raised {type(exc).__name__}: {exc}")
    finally:
        os.chdir(cwd)
    return code, out.getvalue(), err.getvalue()


def _check(code: int, out: str, err: str, argv) -> None:
    assert "Traceback" not in err, err
    if code == 0:
        return
    assert code == 2, (argv, code, err)
    errors = [line for line in err.strip().splitlines() if not line.startswith("conedea: warning: ")]
    assert len(errors) == 1 and errors[0].startswith("conedea: error: "), err
    assert out == ""


def _only(folder: Path, allowed: set[str]) -> None:
    written = {p.name for p in folder.iterdir()} - allowed
    assert not written, f"written outside --out: {sorted(written)}"


@SETTINGS
@given(st.lists(st.tuples(NAMES_OR_TYPOS, VALUES), max_size=4), st.one_of(st.none(), ELEMENTS),
       st.booleans(), st.binary(max_size=6))
def test_any_parameter_file(entries, n, sectioned, garbage):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        lines = ["[material]" if sectioned else ""] + [f"{k} = {_toml_value(v)}" if " " not in k else f'"{k}" = 1'
                                                        for k, v in dict(entries).items()]
        if n is not None:
            lines.append(f"n = {n}")
        path = folder / "speaker.toml"
        path.write_bytes("\n".join(lines).encode() + b"\n" + (garbage if garbage[:1] == b"\xff" else b""))
        argv = ["static", "--voltage", "1000", "--params", path.name]
        _check(*_run(folder, *argv), argv)
        _only(folder, {"speaker.toml"})


@SETTINGS
@given(st.lists(st.tuples(st.sampled_from([n for n in NAMES if n != "n"]), NUMBERS.map(str) | st.text(max_size=6)),
                min_size=1, max_size=3), ELEMENTS)
def test_any_set_value(overrides, n):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        argv = ["static", "--voltage", "1000", "--set", f"n={n}"]
        for name, value in overrides:
            argv += ["--set", f"{name}={value}"]
        _check(*_run(folder, *argv), argv)
        _only(folder, set())


DRIVER_KEYS = st.sampled_from(["kind", "bias", "amplitude", "frequency", "t_start", "mapping", "file", "f_start"])
KINDS = st.sampled_from(["sine", "sqrt", "sweep", "wav", "saw", 3])


@SETTINGS
@given(KINDS, st.dictionaries(DRIVER_KEYS, VALUES, max_size=4),
       st.lists(st.sampled_from(["static", "modes", "spl", "spll", 1]), min_size=0, max_size=3),
       st.dictionaries(st.sampled_from(["fmin", "fmax", "points"]),
                       st.one_of(NUMBERS, st.integers(min_value=-2, max_value=12)), max_size=3),
       st.one_of(st.none(), ELEMENTS), st.sampled_from(["", "[extra]\n", "[simulation]\nduration = 1e9\n"]))
def test_any_scene_file(kind, driver, want, spl, n, extra):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        driver = {"kind": kind, "bias": 1500.0, "amplitude": 300.0, "frequency": 400.0, **driver}
        if isinstance(spl.get("points"), int) and spl["points"] > 12:
            spl["points"] = 12  # small curves: the property is the answer's form
        lines = ["[driver]"] + [f"{k} = {_toml_value(v)}" for k, v in driver.items()]
        lines += ["[results]", "want = [" + ", ".join(_toml_value(w) for w in want) + "]"]
        lines += ["[spl]"] + [f"{k} = {_toml_value(v)}" for k, v in spl.items()]
        if n is not None:
            lines += ["[speaker]", f"elements = {n}"]
        (folder / "scene.toml").write_text("\n".join(lines) + "\n" + extra)
        argv = ["simulate", "scene.toml", "--out", "out"]
        _check(*_run(folder, *argv), argv)
        _only(folder, {"scene.toml", "out"})

"""Scenes: a user names the results wanted; the planner runs only the models they need.

A scene is a TOML file::

    [speaker]                  # optional: a parameter file, overrides, the number of elements
    params = "speaker.toml"    # relative to the scene file; the default is Table 1
    elements = 5
    set = { M_e = 0.006 }

    [driver]                   # the voltage: a drive of conedea_plant.drives (sine | sqrt | sweep | wav | ...)
    kind = "sine"
    bias = 1500.0              # V0 [V]
    amplitude = 600.0          # Va [V]
    frequency = 400.0          # [Hz] (sine, sqrt); sweep: f_start, f_stop, duration; wav: file, mapping;
                               # twotone: f1, f2, ratio (each drive's settings, conedea_plant.drives)

    [results]
    want = ["static", "modes", "spl", "thd", "disc_motion", "node_motion", "current", "pressure"]

    [simulation]               # for the time-domain results
    duration = 0.05            # [s]
    sample_rate = 48000.0      # communication rate [Hz]

    [options]                  # fidelity options (conedea_plant.options: every name of its table)
    integrator = "esdirk3"     # or "trbdf2"
    rtol = 1e-6                # the DEA integrator's relative tolerance (a scene's default: 1e-6)
    radiator = "retarded"      # "far-field" (linear analysis), "none" (no pressure)
    dynamics = "nonlinear"     # "linear": THD of the linearised mechanics under the exact load
    disc_radiation = false
    disc_radiation = false
    air_loading = false        # the air's radiation impedance (Z(w) in modes, spl, periodic thd; its
                               # added mass in the co-simulation's time series and cosim thd)
    scheme = "gauss-seidel"    # or "jacobi"

    [spl]                      # small-signal SPL curve
    fmin = 20.0
    fmax = 3000.0
    points = 200

    [thd]
    method = "periodic"        # or "cosim": the option steady_state

    [accuracy]                 # optional: a relative error; picks the cheapest measured settings
    target = 1e-2              # (elements; for the co-simulation also the rate and the tolerance)

Older spellings of options stay accepted where they were: ``[simulation]`` ``rtol``,
``disc_radiation``, ``scheme`` and ``[thd]`` ``method`` (:data:`OPTION_KEYS`); ``[speaker]
elements`` is the parameter ``n``. An option given twice is refused.

Paths (:data:`RESULT_PATHS`): ``static`` and ``modes`` need the static and linear analysis only;
``spl`` the linear state-space path (no time simulation); ``thd`` the periodic steady-state solver
(or the co-simulation when asked); ``disc_motion``, ``node_motion`` and ``current`` the co-simulation
of the driver and DEA FMUs (no radiator); ``pressure`` adds the radiator FMU and writes a WAV.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from conedea_plant import ConeDEA, ConedeaError, ConedeaWarning, Parameters, default_parameters, drives, load_parameters
from conedea_plant.options import DEFAULT, OptionError, Options
from conedea_plant.options import option as option_spec
from conedea_plant.parameters import apply_overrides, read_toml

from conedea.budget import MAX_FREQUENCY_HZ, MAX_POINTS, MAX_STEPS, MAX_VALUES, MIN_FREQUENCY_HZ
from conedea.io import check_outputs_not_inputs, dumps, ensure_folder, file_identity, locked, write_text

STATIC, LINEAR, PERIODIC, COSIM = "static analysis", "linear analysis", "periodic solver", "co-simulation"
#: result -> the path that delivers it (and, for the co-simulation, whether the radiator is needed)
RESULT_PATHS: dict[str, tuple[str, bool]] = {
    "static": (STATIC, False),
    "modes": (LINEAR, False),
    "spl": (LINEAR, False),
    "thd": (PERIODIC, False),
    "disc_motion": (COSIM, False),
    "node_motion": (COSIM, False),
    "current": (COSIM, False),
    "pressure": (COSIM, True),
}
SECTIONS = {"speaker": {"params", "elements", "set"}, "driver": None, "results": {"want"},
            "simulation": {"duration", "sample_rate", "scheme", "rtol", "disc_radiation", "air_loading"},
            "spl": {"fmin", "fmax", "points"}, "thd": {"method"}, "accuracy": {"target"},
            "options": None}  # [options]: the names of the options table, checked by it
#: (section, key) -> the fidelity option it sets (the [options] table takes every option by name)
OPTION_KEYS = {("simulation", "rtol"): "rtol", ("simulation", "disc_radiation"): "disc_radiation",
               ("simulation", "scheme"): "scheme", ("simulation", "air_loading"): "air_loading",
               ("thd", "method"): "steady_state"}
#: a scene's own defaults of options the table leaves to the path
SCENE_OPTIONS = {"rtol": 1e-6}
#: results -> their quantity in the accuracy table (docs/accuracy.md)
ACCURACY_QUANTITY = {"static": "z_disc", "modes": "eigenfrequencies", "spl": "spl", "thd": "thd"}


class SceneError(ConedeaError, ValueError):
    """A scene file with problems; every one is listed."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


def _suggest(name: str, valid) -> str:
    close = difflib.get_close_matches(name, list(valid), n=2, cutoff=0.5)
    return f" (did you mean {', '.join(close)}?)" if close else f" (valid: {', '.join(sorted(valid))})"


@dataclass(frozen=True)
class Scene:
    params: Parameters
    driver: dict[str, Any]
    want: tuple[str, ...]
    simulation: dict[str, Any] = field(default_factory=dict)
    spl: dict[str, Any] = field(default_factory=dict)
    options: Options = DEFAULT  # the fidelity options (the scene's defaults filled in)
    source: str = "the scene"
    accuracy: dict[str, Any] | None = None  # the target and the settings it chose

    def plan(self) -> dict[str, list[str]]:
        """Which path computes which result (only the paths needed)."""
        plan: dict[str, list[str]] = {}
        for result in self.want:
            path = RESULT_PATHS[result][0]
            if result == "thd" and self.options.steady_state == "cosim":
                path = COSIM
            plan.setdefault(path, []).append(result)
        return plan

    @property
    def needs_radiator(self) -> bool:
        return any(RESULT_PATHS[r][1] for r in self.want)


def load_scene(path: str | Path) -> Scene:
    """Read and check a scene file; every problem is reported at once."""
    path = Path(path)
    data = read_toml(path, "scene file", lambda message: SceneError([message]))
    return scene_from_mapping(data, base=path.parent, source=str(path))


def _number(x: Any) -> bool:
    """A finite TOML number (a boolean is not one)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _band_problems(table: str, values: dict[str, Any], keys) -> list[str]:
    """Positive frequencies [Hz] of ``keys`` outside the band computed in floating point."""
    return [f"{table} {k} = {values[k]:g} Hz is outside {MIN_FREQUENCY_HZ:g} to {MAX_FREQUENCY_HZ:g} Hz, the band "
            "the model computes in floating point" for k in keys
            if _number(values.get(k)) and (0 < values[k] < MIN_FREQUENCY_HZ or values[k] > MAX_FREQUENCY_HZ)]


def scene_from_mapping(data: dict[str, Any], base: Path = Path("."), source: str = "the scene") -> Scene:
    problems: list[str] = []
    data = dict(data)
    for section in data:
        if section not in SECTIONS:
            problems.append(f"unknown section [{section}]{_suggest(section, SECTIONS)} in {source}")
        elif not isinstance(data[section], dict):
            problems.append(f"'{section}' must be a table ([{section}] with its keys), not {data[section]!r}")
    data = {k: v for k, v in data.items() if k not in SECTIONS or isinstance(v, dict)}
    for section, keys in SECTIONS.items():
        if keys is None or not isinstance(data.get(section, {}), dict):
            continue
        for key in data.get(section, {}):
            if key not in keys:
                problems.append(f"unknown key '{key}' in [{section}]{_suggest(key, keys)}")
    speaker = data.get("speaker", {})
    params = _speaker_parameters(speaker, base, problems)
    driver, kind = _driver(data.get("driver", {}), base, problems)
    want = data.get("results", {}).get("want", [])
    if not isinstance(want, list) or not all(isinstance(w, str) for w in want):
        problems.append(f"[results] want = {want!r} must be a list of result names, e.g. want = [\"spl\"]")
        want = []
    elif not want:
        problems.append("[results] want = [...] names no result")
    for w in want:
        if w not in RESULT_PATHS:
            problems.append(f"unknown result '{w}'{_suggest(w, RESULT_PATHS)}")
    options = _scene_options(data, problems)
    if "elements" in options.given():
        if "elements" in speaker:
            problems.append("elements given twice: [speaker] elements and [options] elements")
        elif not problems:
            params = options.apply(params)
    sim = _simulation(data, want, params.n, options, problems)
    spl = {"fmin": 20.0, "fmax": 3000.0, "points": 200}
    spl.update(data.get("spl", {}))
    if not (_number(spl["fmin"]) and _number(spl["fmax"]) and 0 < spl["fmin"] < spl["fmax"]):
        problems.append(f"[spl] needs numbers 0 < fmin < fmax [Hz] (got fmin = {spl['fmin']!r}, fmax = {spl['fmax']!r})")
    if not (isinstance(spl["points"], int) and not isinstance(spl["points"], bool) and spl["points"] >= 1):
        problems.append(f"[spl] points = {spl['points']!r} must be an integer >= 1")
    elif spl["points"] > MAX_POINTS:
        problems.append(f"[spl] points = {spl['points']} exceeds the budget of {MAX_POINTS}")
    problems += _band_problems("[spl]", spl, ("fmin", "fmax"))
    if "thd" in want and kind in drives.DRIVES and not drives.DRIVES[kind].tone:
        problems.append(f"result 'thd' needs a single-tone drive ({', '.join(drives.names('tone'))}; "
                        f"the scene has '{kind}')")
    timed = [w for w in want if RESULT_PATHS.get(w, ("",))[0] == COSIM] + (
        ["thd"] if "thd" in want and options.steady_state == "cosim" else [])
    if timed and kind in drives.DRIVES and not drives.DRIVES[kind].fmu_model:
        problems.append(f"result(s) {', '.join(timed)} need a driver FMU; the {kind} drive has none "
                        f"(choose {', '.join(drives.names('fmu'))})")
    chosen: dict[str, Any] = {}
    target = data.get("accuracy", {}).get("target")
    if target is not None and not problems:
        from conedea.analysis.accuracy import choose

        try:
            rows = [choose(ACCURACY_QUANTITY[w], float(target)) for w in want if w in ACCURACY_QUANTITY]
            if rows and "elements" not in speaker and "elements" not in options.given():
                n = max(int(r["elements"]) for r in rows)
                params = params.replace(n=n)
                chosen["elements"] = n
            if any(RESULT_PATHS[w][0] == COSIM for w in want) or options.steady_state == "cosim":
                row = choose("thd_cosim", float(target))
                if "sample_rate" not in data.get("simulation", {}) and "step" not in options.given():
                    sim["sample_rate"] = chosen["sample_rate"] = row["sample_rate"]
                if "rtol" not in options.given():
                    options = options.replace(rtol=row["rtol"])
                    chosen["rtol"] = row["rtol"]
        except ConedeaError as exc:
            problems.append(f"[accuracy] {exc}")
    if not problems:
        problems += _path_problems(options, want)
    if problems:
        raise SceneError(problems)
    return Scene(params, driver, tuple(want), sim, spl, options, source,
                 {"target": target, "chosen": chosen} if target is not None else None)


def _driver(table: Any, base: Path, problems: list[str]) -> tuple[dict[str, Any], Any]:
    """A scene's [driver] table checked by its drive (:mod:`conedea_plant.drives`): its keys are
    the drive's settings; paths of files are taken relative to the scene file."""
    driver = dict(table)
    kind = driver.pop("kind", None)
    cls = drives.DRIVES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        problems.append(f"[driver] kind = {kind!r} is not one of {', '.join(drives.DRIVES)}")
    else:
        valid = cls.keys()
        for key in driver:
            if key not in valid:
                problems.append(f"unknown key '{key}' in [driver] of kind '{kind}'{_suggest(key, valid)}")
        known = {k: v for k, v in driver.items() if k in valid}
        problems += [f"[driver] {m}" for m in cls.problems(known, "key")]
        problems += _band_problems("[driver]", known, ("frequency", "f1", "f2", "f_start", "f_stop"))
        for setting in cls.all_settings():
            if setting.bound == "file" and isinstance(driver.get(setting.key), str) and driver[setting.key].strip():
                driver[setting.key] = str((base / driver[setting.key]).resolve())
    driver["kind"] = kind
    return driver, kind


def scene_drive(driver: dict[str, Any], model=None) -> drives.Drive:
    """The drive of a scene's (checked) [driver] table."""
    return drives.DRIVES[driver["kind"]].from_keys({k: v for k, v in driver.items() if k != "kind"}, model)


def _speaker_parameters(speaker: dict[str, Any], base: Path, problems: list[str]) -> Parameters:
    """The parameter set of a scene's [speaker] table (problems appended, Table 1 if it fails)."""
    params = default_parameters()
    try:
        if "params" in speaker:
            if not isinstance(speaker["params"], str):
                raise SceneError([f"[speaker] params = {speaker['params']!r} must be the path of a parameter file"])
            params = load_parameters(base / speaker["params"])
        if not isinstance(speaker.get("set", {}), dict):
            raise SceneError([f"[speaker] set = {speaker['set']!r} must be a table, e.g. set = {{ M_e = 0.006 }}"])
        overrides = [f"{k}={v}" for k, v in speaker.get("set", {}).items()]
        if "elements" in speaker:
            overrides.append(f"n={speaker['elements']}")
        if overrides:
            params = apply_overrides(params, overrides)
    except ConedeaError as exc:
        problems += getattr(exc, "problems", [str(exc)])
    return params


def _simulation(data: dict[str, Any], want, n: int, options: Options, problems: list[str]) -> dict[str, Any]:
    """The [simulation] settings (duration, sample rate; the rate from the option ``step`` if given),
    checked against the budgets of a co-simulation (problems appended)."""
    sim = {"duration": 0.05, "sample_rate": 48000.0}
    sim.update({k: v for k, v in data.get("simulation", {}).items() if ("simulation", k) not in OPTION_KEYS})
    for key in ("duration", "sample_rate"):
        if not (_number(sim[key]) and sim[key] > 0):
            problems.append(f"[simulation] {key} = {sim[key]!r} must be > 0")
    if "step" in options.given():
        if "sample_rate" in data.get("simulation", {}):
            problems.append("the communication step given twice: [simulation] sample_rate and [options] step")
        sim["sample_rate"] = 1.0 / options.step
    if _number(sim["duration"]) and _number(sim["sample_rate"]) and any(RESULT_PATHS[w][0] == COSIM for w in want
                                                                        if w in RESULT_PATHS):
        steps = sim["duration"] * sim["sample_rate"]
        columns = 1 + 2 * ("disc_motion" in want) + 4 * (n + 1) * ("node_motion" in want) \
            + 3 * ("current" in want) + ("pressure" in want)
        if steps < 1:  # not one step: the run would record its start alone
            problems.append(f"[simulation] duration = {sim['duration']:g} s is shorter than one communication step "
                            f"(1 / sample_rate = {1 / sim['sample_rate']:.4g} s)")
        elif steps > MAX_STEPS:
            problems.append(f"[simulation] duration x sample_rate = {steps:.4g} communication steps exceeds the "
                            f"budget of {MAX_STEPS:.4g} (shorten the duration or lower the rate)")
        elif steps * columns > MAX_VALUES:
            problems.append(f"[simulation] {steps:.4g} steps x {columns} recorded columns = {steps * columns:.4g} "
                            f"values exceeds the budget of {MAX_VALUES:.4g} (about 5 GB of CSV)")
    return sim


def _scene_options(data: dict[str, Any], problems: list[str]) -> Options:
    """The fidelity options of a scene: its [options] table and the older keys of
    :data:`OPTION_KEYS`, each checked by the options table (problems appended, not raised)."""
    values: dict[str, Any] = {}
    where: dict[str, str] = {}
    given = [("options", key, key) for key in data.get("options", {})]
    given += [(section, key, name) for (section, key), name in OPTION_KEYS.items() if key in data.get(section, {})]
    for section, key, name in given:
        try:
            spec = option_spec(name)
            values[name] = spec.check(data[section][key], label=key)
        except OptionError as exc:
            problems.append(f"[{section}] {exc}")
            continue
        if name in where:
            problems.append(f"the option {name} given twice: {where[name]} and [{section}] {key}")
        where[name] = f"[{section}] {key}"
    return Options(values)


def _path_problems(options: Options, want) -> list[str]:
    """Option values the paths of the wanted results cannot honour (each path's own check)."""
    problems = []
    checks: list[Callable[[], Any]] = []
    if "spl" in want:
        from conedea.analysis.linear import pressure_arguments

        checks.append(lambda: pressure_arguments(options))
    if "thd" in want:
        from conedea.analysis.distortion import thd_path

        checks.append(lambda: thd_path(options))
    timed = [w for w in want if RESULT_PATHS.get(w, ("",))[0] == COSIM] + (
        ["thd"] if "thd" in want and options.steady_state == "cosim" else [])
    if timed:
        from conedea.cosim.speaker import check_options

        timeseries = options.replace(radiator=options.radiator if "pressure" in want else "none")
        checks.append(lambda: check_options(timeseries))
    for check in checks:
        try:
            check()
        except OptionError as exc:
            problems.append(str(exc))
    if "pressure" in want and options.radiator == "none":
        problems.append("result 'pressure' needs a radiator (the scene has radiator = 'none')")
    return problems


def driver_start_values(driver: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The drive's name and its driver FMU's start values for a scene's [driver] table."""
    cls = drives.DRIVES[driver["kind"]]
    values = cls.problems({k: v for k, v in driver.items() if k != "kind"}, "key")
    if values:
        raise SceneError([f"[driver] {m}" for m in values])
    return cls.name, cls.values_from_keys({k: v for k, v in driver.items() if k != "kind"})


@dataclass
class _Run:
    """What every result's function of a scene run shares."""

    scene: Scene
    out: Path
    summary: dict[str, Any]
    progress: Callable[[str, float], None] | None
    fmu_dir: Any
    series: dict  # the time series of the figure, filled by the co-simulation

    @property
    def bias(self) -> float:
        return float(self.scene.driver["bias"])

    @property
    def model(self) -> ConeDEA:
        return ConeDEA(self.scene.params)

    def keep(self, path: Path) -> Path:
        """``path`` was written: list it (only files really written are listed)."""
        self.summary["files"].append(Path(path).name)
        return path


def _static(run: _Run) -> dict[str, Any]:
    from conedea_plant.statics import equilibrium

    from conedea.report import plots

    p, bias, model = run.scene.params, run.bias, run.model
    eq0 = equilibrium(model, 0.0)
    eq = equilibrium(model, bias, start=eq0)
    r, z = eq.nodes
    run.keep(plots.save(plots.profiles({"0 V": eq0.nodes, f"{bias:g} V": (r, z)}, p.r_i, p.r_o),
                        run.out / "static_profiles.png"))
    return {"voltage_V": bias, "z_disc_m": eq.z_disc, "capacitance_F": eq.capacitance,
            "r_m": r.tolist(), "z_m": z.tolist()}


def _modes(run: _Run) -> dict[str, Any]:
    from conedea_plant.linear import linearize, modes

    model = run.model
    lin = linearize(model, run.bias)
    if run.scene.options.air_loading:
        from conedea_plant.air_loading import air_load, modes_in_air

        md = modes_in_air(lin, air_load(model, lin.equilibrium.q))
    else:
        md = modes(lin)
    return {"bias_V": run.bias, "frequencies_hz": md.frequencies_hz.tolist(), "kinds": list(md.kinds)}


def _spl(run: _Run) -> dict[str, Any]:
    from conedea.analysis.linear import LinearPlant, pressure_arguments
    from conedea.report.plots import save
    from conedea.report.plots_linear import spl as plot_spl

    scene, p = run.scene, run.scene.params
    f = np.geomspace(scene.spl["fmin"], scene.spl["fmax"], int(scene.spl["points"]))
    plant = LinearPlant.at_bias(run.model, run.bias, air_loading=scene.options.air_loading)
    curve = plant.spl_curve(f, float(scene.driver["amplitude"]), **pressure_arguments(scene.options))
    run.keep(save(plot_spl(f, curve.spl_db, curve.spl_pumping_db,
                           f"SPL at {p.h_r:g} m, V0 = {run.bias:g} V, Va = {scene.driver['amplitude']:g} V, n = {p.n}"),
                  run.out / "spl.png"))
    return {"frequency_hz": f.tolist(), "spl_db": curve.spl_db.tolist(), "spl_pumping_db": curve.spl_pumping_db.tolist()}


def _thd(run: _Run) -> dict[str, Any]:
    from conedea.analysis.distortion import thd_point

    d = run.scene.driver
    point = thd_point(run.scene.params, run.bias, float(d["amplitude"]), float(d["frequency"]), d["kind"],
                      run.scene.options, fmu_dir=run.fmu_dir)
    return {k: v for k, v in point.as_dict().items() if k != "waveform"}


#: result -> the function computing it from a scene run (the time series are one co-simulation)
RESULT_FUNCTIONS: dict[str, Callable[[_Run], dict[str, Any]]] = {
    "static": _static, "modes": _modes, "spl": _spl, "thd": _thd}


def run_scene(scene: Scene, out: str | Path, progress: Callable[[str, float], None] | None = None,
              fmu_dir=None, series: dict | None = None) -> dict[str, Any]:
    """Compute every result of ``scene`` into ``out``; return a summary (also written as scene.json).

    ``series``, if given, receives the time series drawn in ``timeseries.png`` (name -> (t, values)
    or its min-max envelope (t, low, high), :class:`conedea.report.envelope.Envelope`), for a
    caller's own figure. A second run into the same ``out`` while this one runs is refused (a lock),
    and so is an ``out`` where an output would replace an input (the scene file, the driver's WAV)."""
    check_outputs_not_inputs([Path(out) / name for name in OUTPUT_FILES], [scene.source, scene.driver.get("file")])
    out = ensure_folder(out)
    with locked(out, ".scene.lock", wait=False, what="another simulate"):
        return _run_scene(scene, out, progress, fmu_dir, series)


#: every file a scene run may write into its folder
OUTPUT_FILES = ("scene.json", "timeseries.csv", "timeseries.png", "pressure.wav", "static_profiles.png", "spl.png")


def _run_scene(scene: Scene, out: Path, progress, fmu_dir, series: dict | None) -> dict[str, Any]:
    summary: dict[str, Any] = {"scene": scene.source, "elements": scene.params.n, "plan": scene.plan(),
                               "options": scene.options.given(), "results": {}, "files": [],
                               "accuracy": scene.accuracy}
    run = _Run(scene, out, summary, progress, fmu_dir, {} if series is None else series)
    results = summary["results"]
    # scene.json is written however the run ends: a failure in a later path (say the
    # co-simulation) or SIGINT keeps the results of the earlier ones, with the error beside them
    try:
        for name in scene.want:
            if name in RESULT_FUNCTIONS:
                results[name] = RESULT_FUNCTIONS[name](run)
        timeseries = [w for w in scene.want if w not in RESULT_FUNCTIONS]
        if timeseries:
            _run_cosim(run, timeseries)
    except ConedeaError as exc:
        summary["error"] = str(exc)
        raise
    except KeyboardInterrupt:
        summary["interrupted"] = True
        raise
    finally:
        try:
            write_text(out / "scene.json", dumps(summary, indent=1))
        except ConedeaError:
            if "error" not in summary and "interrupted" not in summary:
                raise  # else the run's own failure is the one reported (a full disk fails scene.json too)
    return summary


def _cosim_options(scene: Scene) -> Options:
    """The options of a scene's co-simulation: the radiator only if the pressure is wanted."""
    return scene.options.with_defaults(**SCENE_OPTIONS).replace(radiator="retarded" if scene.needs_radiator else "none")


def _run_cosim(run: _Run, wanted: list[str]) -> None:
    """The co-simulation of the time-series results; what it computed goes into the summary however it ends."""
    from conedea.report.audio import PressureWavWriter
    from conedea.report.envelope import Envelope
    from conedea.cosim.master import CoSimulation
    from conedea.cosim.speaker import speaker_system

    scene, progress = run.scene, run.progress
    p = scene.params
    kind, start = driver_start_values(scene.driver)
    if kind == "wav":
        import warnings

        from conedea.report.audio import input_wav_warnings

        for problem in input_wav_warnings(start["file"]):
            warnings.warn(ConedeaWarning(problem), stacklevel=2)
    options = _cosim_options(scene)
    system = speaker_system(p, kind, start, options, fmu_dir=run.fmu_dir)
    record = [("driver", "V")]
    if "disc_motion" in wanted:
        record += [("dea", "z_disc"), ("dea", "v_disc")]
    if "node_motion" in wanted:
        record += [("dea", f"{c}[{j}]") for j in range(p.n + 1) for c in ("r", "z", "vr", "vz")]
    if "current" in wanted:
        record += [("dea", "C"), ("dea", "Q"), ("dea", "i")]
    if "pressure" in wanted:
        record += [("radiator", "p")]
    rate = float(scene.simulation["sample_rate"])
    h = 1.0 / rate
    csv = run.out / "timeseries.csv"
    names = ["time"] + [f"{c}.{v}" for c, v in record]
    steps = int(round(float(scene.simulation["duration"]) / h))
    # memory flat in the duration: the rows stream to the CSV, the pressure to the WAV writer, and
    # the figure keeps a min-max envelope of a fixed number of bins
    plot_rows = Envelope(names, steps + 1)
    sinks = [plot_rows.add]
    wav = None
    if "pressure" in wanted:
        wav = PressureWavWriter(run.out / "pressure.wav", rate)
        column = names.index("radiator.p")
        sinks.append(lambda rows: wav.write(rows[:, column]))
    previous = file_identity(csv)  # a timeseries.csv of an earlier run is not this run's
    failed = True
    try:
        CoSimulation(system).run(float(scene.simulation["duration"]), h, record=record,
                                 scheme=options.scheme, output=csv, keep=False, sinks=sinks,
                                 progress=(lambda frac: progress("co-simulation", frac)) if progress else None)
        failed = False
    finally:  # however the run ended, what it computed is kept: the CSV, the figure and the sound so far
        fresh = file_identity(csv) not in (None, previous)
        _keep_cosim(run, plot_rows if fresh and plot_rows.rows else None, wav, f"{kind} drive, n = {p.n}", h,
                    raise_errors=not failed)


def _keep_cosim(run: _Run, rows, wav, title: str, h: float, raise_errors: bool) -> None:
    """The figure of the streamed ``rows`` (a min-max envelope; None: no CSV written) and the WAV, each
    that can be written, into the summary; the temporary samples removed whatever happens. The first
    failure is raised only if the run did not fail (else the run's error is the one reported)."""
    from conedea.report import plots
    from conedea.report.plots import save

    found: dict[str, Any] = {}
    problems: list[ConedeaError] = []
    if rows is not None:
        run.keep(run.out / "timeseries.csv")
        found["timeseries"] = {"file": "timeseries.csv", "rows": rows.rows, "step_s": h, "columns": rows.names}
        shown = ["driver.V", "radiator.p", "dea.z_disc", "dea.v_disc", "dea.i", "dea.C"]
        shown += [n for n in rows.names if n.startswith(("dea.z[", "dea.r["))]
        run.series.update(rows.series(shown))
        try:
            run.keep(save(plots.timeseries(run.series, title), run.out / "timeseries.png"))
        except ConedeaError as exc:
            problems.append(exc)
    if wav is not None:
        try:
            if wav.frames:
                written = wav.close()
                run.keep(written.path)
                found["pressure"] = {"wav": written.path.name, "peak_pa": written.peak_pa, "samples": written.samples,
                                     "pascal_per_full_scale": written.pascal_per_full_scale}
        except ConedeaError as exc:
            problems.append(exc)
        finally:
            wav.discard()
    run.summary["results"].update(found)
    if problems and raise_errors:
        raise problems[0]

"""One co-simulation run from a Scenario: build units, connections, master, observers; write outputs.

``run_scenario(scenario, out_dir)`` is the one entry point (the CLI's `cosim run`, the
step-size study and sweeps use it). It

1. checks the scenario's FMU (exists, is an FMI 2.0/3.0 co-simulation FMU; ``builtin`` is
   built on demand into the cache, see :func:`builtin_fmu_path`) and, once the units are
   built, every reference into their variables, reporting all problems with their YAML
   lines (ScenarioError, exit 2);
2. runs the master with observers: a streaming recorder (``timeseries.parquet``, pandas
   opens it; a crash keeps what was streamed), the paper's EF and crest factors, the
   suspension breakdowns, the interface energy residual, a divergence watch and a
   progress bar;
3. writes ``summary.json`` and PNG plots into out_dir (also after a failure: partial
   results are kept) and returns a :class:`RunSummary` (status ``ok`` / ``diverged`` /
   ``failed`` / ``interrupted``).

Units: SI throughout; time in s; the summary's accelerations in m/s2 and rad/s2.
Signs: those of docs/architecture.md (compression positive at the cylinders).
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import BadInput, CosimError, Problem, RunFailed, ScenarioError, UnitError
from cosim.scenario import (
    GaussSeidelSpec,
    IterativeSpec,
    LinearImplicitSpec,
    Scenario,
    _fmt_loc,
    check_scenario,
    expand_connections,
    expand_outputs,
    split_endpoint,
)

__all__ = [
    "RunSummary",
    "run_scenario",
    "builtin_fmu_path",
    "build_units",
    "choose_out_dir",
    "DivergenceWatch",
    "breakdown_episodes",
    "EPISODE_GAP_S",
    "MAX_ABS_BOUNCE_ACC_M_PER_S2",
    "MAX_ABS_PITCH_RAD",
    "TIMESERIES_FILE",
    "SUMMARY_FILE",
]

TIMESERIES_FILE = "timeseries.parquet"
SUMMARY_FILE = "summary.json"
# A run whose hull exceeds these has left physics (100 g; a hull pitched past ~57 deg
# has overturned): it is reported as diverged, not as a result.
MAX_ABS_BOUNCE_ACC_M_PER_S2 = 1000.0
MAX_ABS_PITCH_RAD = 1.0
# Contacts with a stop closer than this (s) count as one breakdown episode (chatter).
EPISODE_GAP_S = 0.05
# Sign of the power into the chassis at a cylinder port: compression-positive force on
# a compression-positive velocity is power absorbed by the hydraulics (correction.py).
_SUSPENSION_PORT_SIGN = -1.0


# ---------------------------------------------------------------- summary
@dataclass
class RunSummary:
    """What one run gives: the paper's metrics, breakdowns, timing, status.

    EF and CF_* are dimensionless; peak_bounce_acc in m/s2; times in s;
    real_time_factor = simulated_time_s / wall_time_s (> 1 is faster than real time).
    """

    scenario: str
    status: str
    message: str = ""
    stop_reason: str = ""  # the master's: completed | stopped (a unit error) | failed | interrupted
    EF: float = math.nan
    CF_BA: float = math.nan
    CF_BD: float = math.nan
    CF_AA: float = math.nan
    CF_PA: float = math.nan
    peak_bounce_acc: float = math.nan
    breakdowns: list[dict[str, Any]] = field(default_factory=list)
    breakdown_episodes: list[dict[str, Any]] = field(default_factory=list)
    simulated_time_s: float = 0.0
    wall_time_s: float = 0.0
    real_time_factor: float = math.nan
    track: str = ""
    master: dict[str, Any] = field(default_factory=dict)
    steps: int = 0
    energy: dict[str, Any] = field(default_factory=dict)
    energy_residual_J: float = math.nan
    ride_window_s: list[float | None] = field(default_factory=list)
    out_dir: str | None = None
    files: dict[str, str] = field(default_factory=dict)
    series: Any = None  # in-memory columns asked for by the caller (keep_series), not serialised

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN becomes None)."""
        d = {k: v for k, v in self.__dict__.items() if k != "series"}
        return _jsonable(d)


def _jsonable(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "item") and callable(x.item):  # numpy scalars
        return _jsonable(x.item())
    return x


# ---------------------------------------------------------------- FMU file
def builtin_fmu_path() -> Path:
    """The project's hydropneumatic FMU, built on demand into the cache.

    Cache: $COSIM_CACHE_DIR or ~/.cache/hydrocosim, one folder per source digest, so a
    changed physics source builds a new FMU. A file lock keeps parallel runs (sweeps) from
    building the same FMU twice.
    """
    from fmus.build import FMU_NAME, build_fmu, source_digest

    root = Path(os.environ.get("COSIM_CACHE_DIR") or Path.home() / ".cache" / "hydrocosim")
    folder = root / "fmu" / source_digest()[:16]
    dest = folder / f"{FMU_NAME}.fmu"
    if dest.exists():
        return dest
    folder.mkdir(parents=True, exist_ok=True)
    import fcntl

    with open(folder / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not dest.exists():
                built = build_fmu(folder, force=False)
                if built != dest:
                    os.replace(built, dest)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return dest


# ---------------------------------------------------------------- units
def build_units(scenario: Scenario, fmu_path: Path) -> dict[str, Any]:
    """The scenario's two units: 'hydraulics' (FMU on fmpy) and 'chassis' (PyBullet).

    Parameters are applied as start values; the chassis gets the scenario's road, track
    and speed (km/h -> m/s).
    """
    from cosim.units.fmu import FMUUnit
    from cosim.fmi.vendor import hydraulics_variables

    # the FMU's references (through its mapping, if any) are checked with YAML lines before it is loaded
    check_scenario(scenario, {"hydraulics": hydraulics_variables(scenario, fmu_path)})
    try:
        from cosim.units.chassis import ChassisUnit
    except ImportError as exc:
        raise RunFailed(f"the PyBullet chassis unit (cosim.units.chassis) is not available: {exc}") from None

    hyd_spec = scenario.units.hydraulics
    ch_spec = scenario.units.chassis
    params = ch_spec.parameters.model_copy(update={"speed_m_per_s": scenario.speed_kmh / 3.6})
    units: dict[str, Any] = {}
    start = dict(hyd_spec.parameters)
    # The master's first exchange reads the FMU's outputs before it sets their inputs:
    # start the FMU's cylinder displacements where the chassis starts (every wheel at
    # static_compression_m on flat ground) so the first force is not that of x = 0.
    for s, t, g, o, _ in expand_connections(scenario):
        unit, var = split_endpoint(t)
        if unit == "hydraulics" and s == f"chassis.{var}" and var.endswith(".displacement") \
                and var.startswith("cylinder[") and var not in start:
            start[var] = g * params.static_compression_m + o
    try:
        if hyd_spec.mapping:
            from cosim.units.mapped import MappedFMUUnit

            units["hydraulics"] = MappedFMUUnit(fmu_path, mapping=hyd_spec.mapping, name="hydraulics", parameters=start)
        else:
            units["hydraulics"] = FMUUnit(fmu_path, name="hydraulics", parameters=start)
        units["chassis"] = ChassisUnit(name="chassis", params=params, road=scenario.road.to_chassis_road(),
                                       track=ch_spec.track)
    except BaseException:
        for u in units.values():
            with contextlib.suppress(Exception):
                u.terminate()
        raise
    return units


# ---------------------------------------------------------------- observers
class DivergenceWatch:
    """Stops the run (UnitError) when a state turns non-finite or the hull explodes.

    Checks every numeric column of the row (what the master reads for connections and
    observers) that is finite at the start for NaN/inf (one sum per row) and |hull.az| against
    max_abs_bounce_acc_m_per_s2, |hull.pitch| against max_abs_pitch_rad.
    """

    def __init__(self, *, unit: str = "chassis", max_abs_bounce_acc_m_per_s2: float = MAX_ABS_BOUNCE_ACC_M_PER_S2,
                 max_abs_pitch_rad: float = MAX_ABS_PITCH_RAD) -> None:
        self.unit = unit
        self.limits = (max_abs_bounce_acc_m_per_s2, max_abs_pitch_rad)
        self.tripped: str | None = None
        self._num: list[int] = []
        self._watch: list[tuple[int, float, str]] = []
        self._cols: list[str] = []

    def needs(self, available: list[str]) -> list[str]:
        return [c for c in (f"{self.unit}.hull.az", f"{self.unit}.hull.pitch") if c in available]

    def start(self, info: Any) -> None:
        self._cols = list(info.columns)
        self._num = [i for i, c in enumerate(info.columns)
                     if c == "time" or (info.variables.get(c) is None or info.variables[c].type in ("Real", "Integer"))]
        self._watch = []
        for var, lim in zip(("hull.az", "hull.pitch"), self.limits):
            name = f"{self.unit}.{var}"
            if name in info.columns:
                self._watch.append((info.columns.index(name), lim, name))

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        if n == 0:  # columns undefined from the start (e.g. track.tension of the band: NaN) are not states
            self._num = [i for i in self._num if math.isfinite(row[i])]
        s = 0.0
        for i in self._num:
            s += row[i]
        if not math.isfinite(s):
            bad = [self._cols[i] for i in self._num if not math.isfinite(row[i])]
            self._trip(t, f"non-finite values at t = {t:.6g} s in {', '.join(bad[:5]) or 'an overflowing sum'}")
        for i, lim, name in self._watch:
            if abs(row[i]) > lim:
                self._trip(t, f"|{name}| = {abs(row[i]):.3g} exceeds {lim:g} at t = {t:.6g} s")

    def _trip(self, t: float, why: str) -> None:
        self.tripped = f"diverged: {why}"
        raise UnitError(self.tripped, unit=self.unit, time=t)

    def finish(self, result: Any) -> None:
        pass


class _Decimated:
    """Passes every n-th row (and the last one) on to an inner observer."""

    def __init__(self, inner: Any, every: int) -> None:
        self.inner, self.every = inner, every
        self._last: tuple[int, float, list[Any]] | None = None

    def needs(self, available: list[str]) -> list[str] | None:
        needs = getattr(self.inner, "needs", None)
        return needs(available) if needs is not None else None

    def start(self, info: Any) -> None:
        self.inner.start(info)

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        if n % self.every == 0:
            self.inner.observe(n, t, row)
            self._last = None
        else:
            self._last = (n, t, list(row))

    def finish(self, result: Any) -> None:
        if self._last is not None:
            self.inner.observe(*self._last)
        self.inner.finish(result)


class _Progress:
    """tqdm progress bar over the macro steps, updated about 200 times per run."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.bar = None
        self._every = 1
        self._done = 0

    def needs(self, available: list[str]) -> list[str]:
        return []

    def start(self, info: Any) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=info.n_steps, desc=self.label, unit="step", leave=False, mininterval=0.5,
                        disable=None)
        self._every = max(1, info.n_steps // 200)

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        if n and n % self._every == 0 and self.bar is not None:
            self.bar.update(n - self._done)
            self._done = n

    def finish(self, result: Any) -> None:
        if self.bar is not None:
            self.bar.update(max(0, result.steps - self._done))
            self.bar.close()


# ---------------------------------------------------------------- the run
def _references(scenario: Scenario, units: Mapping[str, Any]) -> None:
    variables = {name: dict(u.variables()) for name, u in units.items()}
    check_scenario(scenario, variables)


def _algorithm(scenario: Scenario) -> Any:
    from cosim.algorithms.linear_implicit import LinearImplicit
    from cosim.algorithms.stepping import GaussSeidel, Iterative

    a = scenario.master.algorithm
    if isinstance(a, GaussSeidelSpec):
        return GaussSeidel(order=list(a.order))
    if isinstance(a, IterativeSpec):
        return Iterative(rel_tol=a.rel_tol, abs_tol=a.abs_tol, max_iterations=a.max_iterations,
                         relaxation=a.relaxation)
    if isinstance(a, LinearImplicitSpec):
        return LinearImplicit(receiver=a.receiver, jacobian=a.jacobian, perturbation=a.perturbation,
                              refresh_every=a.refresh_every, max_refinements=a.max_refinements,
                              refine_rel_tol=a.refine_rel_tol, refine_abs_tol=a.refine_abs_tol_n)
    return "jacobi"


def _substeps(scenario: Scenario) -> dict[str, int]:
    h = scenario.master.macro_step_s
    out = {}
    step = scenario.units.hydraulics.step_s
    if step is not None and step < h:
        # the internal step never exceeds the one asked for
        out["hydraulics"] = max(1, math.ceil(h / step - 1e-9))
    return out


def _fmu_path(scenario: Scenario) -> Path:
    spec = scenario.units.hydraulics
    loc = ("units", "hydraulics", "path")
    if spec.path == "builtin":
        from fmus.build import FMUBuildError

        try:
            return builtin_fmu_path()
        except (CosimError, FMUBuildError) as exc:
            raise ScenarioError(scenario.source.path, [Problem(_fmt_loc(loc), f"building the builtin FMU failed: {exc}",
                                                               scenario.source.line(loc))]) from None
    path = Path(spec.path)
    from cosim.fmi.description import fmu_problem

    why = fmu_problem(path)
    if why:
        raise ScenarioError(scenario.source.path, [Problem(_fmt_loc(loc), why, scenario.source.line(loc))])
    return path


def run_scenario(
    scenario: Scenario,
    out_dir: Path | str | None,
    *,
    units: Mapping[str, Any] | None = None,
    progress: bool = False,
    plots: bool = True,
    keep_series: Sequence[str] | None = None,
    observers: Sequence[Any] = (),
) -> RunSummary:
    """Run one scenario; write timeseries.parquet, summary.json and plots into out_dir.

    scenario: a validated Scenario; out_dir: folder for the outputs (created; None writes
    nothing). units: prebuilt units by name (tests, custom units) instead of building
    them from the scenario; progress: show a tqdm bar; plots: write the PNGs;
    keep_series: column names ('time', 'unit.variable') to keep in memory
    (RunSummary.series, a dict of lists); observers: extra read-only observers.
    Raises ScenarioError/BadInput for bad input (before the run starts); a run that
    starts and fails returns a summary with status != 'ok' (see RunSummary.message).
    """
    from cosim.connections import Connection
    from cosim.master import Event, Master, System
    from cosim.algorithms.correction import EnergyCorrection, find_power_ports
    from cosim.observers import Breakdowns, InterfaceEnergy, MemoryRecorder, Recorder, RideMetrics

    out = Path(out_dir) if out_dir is not None else None
    built = units is None
    if built:
        fmu_path = _fmu_path(scenario)
        from cosim.fmi.vendor import apply_capabilities

        scenario = apply_capabilities(scenario, fmu_path)  # rollback for iterative; a fixed-step FMU's step
        units = build_units(scenario, fmu_path)
    try:
        _references(scenario, units)
        conns = [Connection(s, t, g, o) for s, t, g, o, _ in expand_connections(scenario)]
        system = System(units=[units["hydraulics"], units["chassis"]], connections=conns)
        events = []
        for ev in sorted(scenario.events, key=lambda e: e.time_s):
            for name, value in ev.writes().items():
                u, var = split_endpoint(name)
                events.append(Event(time_s=ev.time_s, unit=u, variable=var, value=value))
        variables = {n: dict(u.variables()) for n, u in units.items()}
        recorded = ["time"] + expand_outputs(scenario, variables)
        w0, w1 = scenario.outputs.ride_window_s
        ride = RideMetrics(unit="chassis", t_start_s=w0, t_end_s=w1)
        breaks = Breakdowns(unit="hydraulics") if "cylinder[1].end_stop" in variables["hydraulics"] else None
        energy = InterfaceEnergy()
        watch = DivergenceWatch(unit="chassis")
        obs: list[Any] = [watch, ride, energy] + ([breaks] if breaks else [])
        mem = MemoryRecorder(columns=list(keep_series)) if keep_series else None
        if mem is not None:
            obs.append(mem)
        recorder = None
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            recorder = Recorder(out / TIMESERIES_FILE, columns=recorded, flush_every=1000)
            obs.append(_Decimated(recorder, scenario.outputs.decimation) if scenario.outputs.decimation > 1 else recorder)
        obs.extend(observers)
        if progress:
            obs.append(_Progress(scenario.display_name))
        m = scenario.master
        ports = find_power_ports(system.connections, system.variables, sign=_SUSPENSION_PORT_SIGN)
        if m.energy_correction and not ports:
            loc = ("master", "energy_correction")
            raise ScenarioError(scenario.source.path, [Problem(
                _fmt_loc(loc), "no force/velocity port among the connections (a force in N into a unit paired "
                "with a velocity in m/s out of it, same cylinder/tension prefix); the correction needs one",
                scenario.source.line(loc))])
        # with the correction off the same bookkeeping still measures the energy residual
        correction = EnergyCorrection(ports=ports, sign=_SUSPENSION_PORT_SIGN, apply=m.energy_correction) \
            if ports else None
        master = Master(system, macro_step=m.macro_step_s, algorithm=_algorithm(scenario),
                        start_time=m.start_time_s, extrapolation=m.extrapolation, correction=correction,
                        observers=obs, events=events, substeps=_substeps(scenario), feedthrough=m.feedthrough)
        result = master.run(t_end=m.end_time_s)
    finally:
        if built:
            for u in units.values():
                with contextlib.suppress(Exception):
                    u.terminate()
    status = {"completed": "ok", "interrupted": "interrupted"}.get(result.status, "failed")
    if watch.tripped:
        status = "diverged"
    ridesum = ride.summary()
    en = energy.summary()
    sim = result.end_time_s - result.start_time_s
    summary = RunSummary(
        scenario=scenario.display_name,
        status=status,
        message=result.message,
        stop_reason=result.status,
        EF=ridesum["EF"], CF_BA=ridesum["CF_BA"], CF_BD=ridesum["CF_BD"], CF_AA=ridesum["CF_AA"],
        CF_PA=ridesum["CF_PA"], peak_bounce_acc=ridesum["peak_bounce_acc"],
        breakdowns=list(breaks.events) if breaks else [],
        breakdown_episodes=breakdown_episodes(breaks.events if breaks else []),
        simulated_time_s=sim,
        wall_time_s=result.wall_time_s,
        real_time_factor=sim / result.wall_time_s if result.wall_time_s > 0 else math.nan,
        track=scenario.units.chassis.track,
        master={**m.model_dump(mode="json"), "algorithm_state": result.algorithm, "substeps": _substeps(scenario)},
        steps=result.steps,
        energy=en,
        energy_residual_J=sum(abs(p["total_J"]) for p in en.values()) if en else math.nan,
        ride_window_s=list(ridesum["window_s"]),
        out_dir=str(out) if out is not None else None,
    )
    if mem is not None:
        summary.series = {c: mem.column(c) for c in mem.columns}
    if out is not None:
        summary.files["timeseries"] = TIMESERIES_FILE
        if plots and recorder is not None and recorder.rows_written > 1:
            try:
                from cosim.plots import plot_run

                summary.files["plots"] = [p.name for p in plot_run(out / TIMESERIES_FILE, out)]
            except Exception as exc:  # noqa: BLE001 - a plot must not lose the run's results
                summary.files["plots_error"] = f"{type(exc).__name__}: {exc}"
        (out / SUMMARY_FILE).write_text(json.dumps(summary.as_dict(), indent=2) + "\n", encoding="utf-8")
        (out / "scenario.json").write_text(
            json.dumps(_jsonable(scenario.model_dump(mode="json", by_alias=True)), indent=2) + "\n", encoding="utf-8")
    return summary


def breakdown_episodes(events: Sequence[Mapping[str, Any]], *, gap_s: float = EPISODE_GAP_S) -> list[dict[str, Any]]:
    """Stop contacts of one cylinder at one stop, less than gap_s apart, merged into episodes.

    A piston chattering on its stop gives one breakdown event per contact; an episode is
    what a reader means by "cylinder 2 hit its bottom stop at 4.17 s": cylinder, stop,
    start_s, end_s (None if still there), contacts, time_at_stop_s.
    """
    out: list[dict[str, Any]] = []
    open_: dict[tuple[int, str], dict[str, Any]] = {}
    for ev in sorted(events, key=lambda e: e["start_s"]):
        key = (ev["cylinder"], ev["stop"])
        ep = open_.get(key)
        if ep is not None and ep["end_s"] is not None and ev["start_s"] - ep["end_s"] <= gap_s:
            ep["end_s"] = ev["end_s"]
            ep["contacts"] += 1
            ep["time_at_stop_s"] += ev["duration_s"] or 0.0
            continue
        ep = {"cylinder": ev["cylinder"], "stop": ev["stop"], "start_s": ev["start_s"], "end_s": ev["end_s"],
              "contacts": 1, "time_at_stop_s": ev["duration_s"] or 0.0}
        open_[key] = ep
        out.append(ep)
    return out


# ---------------------------------------------------------------- output folder
def choose_out_dir(requested: Path | None, *, default: Path) -> tuple[Path, str | None]:
    """The folder to write into, never overwriting a user's files silently.

    requested: --out (None: default). An absent or empty folder is used as is; a folder
    with contents gets a new subfolder run-YYYYmmdd-HHMMSS[-k] and the note says so.
    A path that is an existing file is BadInput.
    """
    base = Path(requested) if requested is not None else Path(default)
    if base.exists() and not base.is_dir():
        raise BadInput(f"--out {base}: exists and is not a folder")
    if not base.exists() or not any(base.iterdir()):
        return base, None
    stamp = _dt.datetime.now().strftime("run-%Y%m%d-%H%M%S")
    cand = base / stamp
    k = 1
    while cand.exists():
        k += 1
        cand = base / f"{stamp}-{k}"
    return cand, f"{base} is not empty; writing into the new subfolder {cand}"

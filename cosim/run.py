"""One co-simulation run from a Scenario: build units, connections, master, observers; write outputs.

``run_scenario(scenario, out_dir)`` is the one entry point (the CLI's `cosim run`, the
step-size study, sweeps and :func:`cosim.simulate` use it). It

1. builds every unit the scenario names and checks every reference into their
   variables (cosim.scenario.assemble: FMU files, mappings, parameters, capabilities,
   connections, events, held inputs, every input accounted for, recorded outputs),
   reporting all problems at once with their YAML lines (ScenarioError, exit 2);
2. runs the master with observers: a streaming recorder (``timeseries.parquet``, pandas
   opens it; a crash keeps what was streamed), the paper's EF and crest factors (of the
   chassis), the suspension breakdowns (every unit's ``cylinder[i].end_stop``), the
   interface energy residual, a divergence watch and a progress bar;
3. writes ``summary.json`` and PNG plots into out_dir (also after a failure: partial
   results are kept; an internal error's traceback goes to ``run.log`` there) and returns
   a :class:`RunSummary` (status ``ok`` / ``diverged`` / ``failed`` / ``interrupted``).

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

from cosim.errors import BadInput, CosimError, Problem, UnitError
from cosim.scenario import Scenario, assemble
from cosim.units.fmu_spec import builtin_fmu_path

__all__ = [
    "RunSummary",
    "run_scenario",
    "builtin_fmu_path",
    "build_units",
    "LOG_FILE",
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
LOG_FILE = "run.log"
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

    EF and CF_* are dimensionless; peak_bounce_acc in m/s2; times in s (wall_time_s: the
    master's run, units' setup to observers' finish; loop_time_s: its macro-step loop);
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
    loop_time_s: float = 0.0
    real_time_factor: float = math.nan
    track: str = ""
    master: dict[str, Any] = field(default_factory=dict)
    steps: int = 0
    energy: dict[str, Any] = field(default_factory=dict)
    energy_residual_J: float = math.nan
    ride_window_s: list[float | None] = field(default_factory=list)
    ride_sample_s: float = math.nan
    out_dir: str | None = None
    files: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)  # what a run that finished still got wrong (e.g. a mapping sign)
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


# ---------------------------------------------------------------- units
def build_units(scenario: Scenario) -> dict[str, Any]:
    """Every unit the scenario names, built (not yet set up), by name, in the scenario's
    order; ScenarioError (exit 2) with every problem of every unit and reference."""
    return assemble(scenario).units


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
        self._first = True

    def needs(self, available: list[str]) -> list[str]:
        return [c for c in (f"{self.unit}.hull.az", f"{self.unit}.hull.pitch") if c in available]

    def start(self, info: Any) -> None:
        self._cols = list(info.columns)
        self._num = [i for i, c in enumerate(info.columns)
                     if c == "time" or (info.variables.get(c) is None or info.variables[c].type in ("Real", "Integer"))]
        self._watch = []
        self._first = True
        for var, lim in zip(("hull.az", "hull.pitch"), self.limits):
            name = f"{self.unit}.{var}"
            if name in info.columns:
                self._watch.append((info.columns.index(name), lim, name))

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        import numpy as np

        self.observe_block(np.asarray([row], dtype=np.float64))

    def observe_block(self, rows: Any) -> None:
        """Trip at the first row of the block with a non-finite state or a hull past its limit."""
        import numpy as np

        if self._first:  # columns undefined from the start (e.g. track.tension of the band: NaN) are not states
            self._first = False
            self._num = [i for i in self._num if math.isfinite(rows[0, i])]
        sub = rows[:, self._num]
        with np.errstate(over="ignore", invalid="ignore"):
            bad = ~np.isfinite(sub.sum(axis=1)) | ~np.isfinite(sub).all(axis=1)
        over = [np.abs(rows[:, i]) > lim for i, lim, _ in self._watch]
        hit = bad.copy()
        for o in over:
            hit |= o
        if not hit.any():
            return
        j = int(np.argmax(hit))
        t = float(rows[j, 0])
        if bad[j]:
            names = [self._cols[i] for i in self._num if not math.isfinite(rows[j, i])]
            self._trip(t, f"non-finite values at t = {t:.6g} s in {', '.join(names[:5]) or 'an overflowing sum'}")
        for (i, lim, name), o in zip(self._watch, over):
            if o[j]:
                self._trip(t, f"|{name}| = {abs(rows[j, i]):.3g} exceeds {lim:g} at t = {t:.6g} s")

    def _trip(self, t: float, why: str) -> None:
        self.tripped = f"diverged: {why}"
        raise UnitError(self.tripped, unit=self.unit, time=t)

    def finish(self, result: Any) -> None:
        pass


class _Decimated:
    """Passes every n-th row (and the last one) on to an inner observer."""

    def __init__(self, inner: Any, every: int) -> None:
        self.inner, self.every = inner, every
        self._last: tuple[int, float, Any] | None = None
        self._n = 0  # rows seen (observe_block)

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

    def observe_block(self, rows: Any) -> None:
        import numpy as np

        n0, self._n = self._n, self._n + len(rows)
        ns = np.arange(n0, self._n)
        keep = ns % self.every == 0
        if hasattr(self.inner, "observe_block"):
            if keep.any():
                self.inner.observe_block(rows[keep])
        else:
            for k in np.flatnonzero(keep):
                self.inner.observe(int(ns[k]), float(rows[k, 0]), rows[k].tolist())
        self._last = None if keep[-1] else (self._n - 1, float(rows[-1, 0]), rows[-1:])

    def finish(self, result: Any) -> None:
        if self._last is not None:
            n, t, last = self._last
            if isinstance(last, list):
                self.inner.observe(n, t, last)
            elif hasattr(self.inner, "observe_block"):
                self.inner.observe_block(last)
            else:
                self.inner.observe(n, t, last[0].tolist())
        self.inner.finish(result)


class _Progress:
    """tqdm progress bar over the macro steps, updated about 200 times per run."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.bar = None
        self._every = 1
        self._done = 0
        self._rows = 0

    def needs(self, available: list[str]) -> list[str]:
        return []

    def start(self, info: Any) -> None:
        from tqdm import tqdm

        # in ticks of the master's macro step: a variable-step run's steps are whole numbers of them
        self.bar = tqdm(total=info.n_steps, desc=self.label, unit="step", leave=False, mininterval=0.5,
                        disable=None)
        self._every = max(1, info.n_steps // 200)
        self._t0, self._h = info.start_time_s, info.macro_step_s
        self._next = self._every

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        k = round((t - self._t0) / self._h)
        if k >= self._next and self.bar is not None:
            self.bar.update(k - self._done)
            self._done = k
            self._next = k + self._every

    def observe_block(self, rows: Any) -> None:
        self._rows += len(rows)
        n = self._rows - 1  # steps done
        if n - self._done >= self._every and self.bar is not None:
            self.bar.update(n - self._done)
            self._done = n

    def finish(self, result: Any) -> None:
        if self.bar is not None:
            self.bar.update(max(0, round((result.end_time_s - result.start_time_s) / result.macro_step_s) - self._done))
            self.bar.close()


# ---------------------------------------------------------------- the run
def run_scenario(
    scenario: Scenario,
    out_dir: Path | str | None,
    *,
    units: Mapping[str, Any] | None = None,
    progress: bool = False,
    plots: bool = True,
    keep_series: Sequence[str] | bool | None = None,
    observers: Sequence[Any] = (),
) -> RunSummary:
    """Run one scenario; write timeseries.parquet, summary.json and plots into out_dir.

    scenario: a validated Scenario; out_dir: folder for the outputs (created; None writes
    nothing). units: prebuilt units by name (tests, custom Python units) used instead of
    building those entries (the caller owns them); progress: show a tqdm bar; plots:
    write the PNGs; keep_series: column names ('time', 'unit.variable') to keep in memory
    (RunSummary.series, a dict of lists); observers: extra read-only observers.
    Raises ScenarioError/BadInput for bad input (before the run starts); a run that
    starts and fails returns a summary with status != 'ok' (see RunSummary.message).
    """
    from cosim.algorithms.correction import EnergyCorrection, find_power_ports
    from cosim.master import Master, System
    from cosim.observers import Breakdowns, InterfaceEnergy, MemoryRecorder, PortSignCheck, Recorder, RideMetrics

    out = Path(out_dir) if out_dir is not None else None
    built = units is None
    if built:
        units = build_units(scenario)
    asm = None
    try:
        asm = assemble(scenario, units)  # builds the units not given (released below)
        res = asm.resolved
        system = System(units=list(asm.units.values()), connections=asm.connections())
        variables = system.variables
        recorded = ["time"] + res.recorded
        w0, w1 = scenario.outputs.ride_window_s
        ride = RideMetrics(unit=res.chassis, t_start_s=w0, t_end_s=w1,
                           sample_interval_s=scenario.outputs.ride_sample_s) if res.chassis else None
        stops = _end_stop_columns(variables)
        breaks = Breakdowns(columns=stops, sample_interval_s=scenario.outputs.ride_sample_s) if stops else None
        energy = InterfaceEnergy()
        watch = DivergenceWatch(unit=res.chassis)
        signs = PortSignCheck.for_units(scenario, asm.units)
        obs: list[Any] = [watch] + ([ride] if ride else []) + [energy] + ([breaks] if breaks else []) \
            + ([signs] if signs else [])
        keep = recorded if keep_series is True else keep_series
        mem = MemoryRecorder(columns=list(keep)) if keep else None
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
            from cosim.errors import ScenarioError
            from cosim.scenario import format_location

            loc = ("master", "energy_correction")
            raise ScenarioError(scenario.source.path, [Problem(
                format_location(loc), "no force/velocity port among the connections (a force in N into a unit paired "
                "with a velocity in m/s out of it, same cylinder/tension prefix); the correction needs one",
                scenario.source.line(loc))])
        # with the correction off the same bookkeeping still measures the energy residual
        correction = EnergyCorrection(ports=ports, sign=_SUSPENSION_PORT_SIGN, apply=m.energy_correction) \
            if ports else None
        master = Master(system, macro_step=m.macro_step_s, algorithm=m.algorithm.build(scenario.stepping_order()),
                        start_time=m.start_time_s, extrapolation=m.extrapolation, correction=correction,
                        observers=obs, events=asm.events(), substeps=asm.substeps, feedthrough=m.feedthrough,
                        output_interval=scenario.outputs.ride_sample_s, compiled=m.compiled_loop)
        result = master.run(t_end=m.end_time_s)
    finally:
        if asm is not None:
            asm.terminate()
        if built:
            for u in units.values():
                with contextlib.suppress(Exception):
                    u.terminate()
    status = {"completed": "ok", "interrupted": "interrupted"}.get(result.status, "failed")
    message = result.message
    warnings: list[str] = []
    if watch.tripped:
        status = "diverged"
        hint = signs.hint() if signs else ""
        if hint:
            message = f"{message}; {hint}"
    elif signs is not None and (w := signs.warning()):
        warnings.append(w)
    if out is not None and result.error is not None and result.status == "failed":
        log = _write_log(out, result)
        if log is not None and not isinstance(result.error, CosimError):
            message = f"internal error: {message} (traceback in {log})"
    ridesum = ride.summary() if ride else {k: math.nan for k in ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA",
                                                                  "peak_bounce_acc")} | {"window_s": [None, None]}
    en = energy.summary()
    sim = result.end_time_s - result.start_time_s
    chassis_spec = next((u.spec for u in scenario.unit_instances() if u.name == res.chassis), None)
    summary = RunSummary(
        scenario=scenario.display_name,
        status=status,
        message=message,
        warnings=warnings,
        stop_reason=result.status,
        EF=ridesum["EF"], CF_BA=ridesum["CF_BA"], CF_BD=ridesum["CF_BD"], CF_AA=ridesum["CF_AA"],
        CF_PA=ridesum["CF_PA"], peak_bounce_acc=ridesum["peak_bounce_acc"],
        breakdowns=list(breaks.events) if breaks else [],
        breakdown_episodes=breakdown_episodes(breaks.events if breaks else []),
        simulated_time_s=sim,
        wall_time_s=result.wall_time_s,
        loop_time_s=result.loop_time_s,
        real_time_factor=sim / result.wall_time_s if result.wall_time_s > 0 else math.nan,
        track=getattr(chassis_spec, "track", ""),
        master={**m.model_dump(mode="json"), "algorithm_state": result.algorithm, "substeps": dict(asm.substeps)},
        steps=result.steps,
        energy=en,
        energy_residual_J=sum(abs(p["total_J"]) for p in en.values()) if en else math.nan,
        ride_window_s=list(ridesum["window_s"]),
        ride_sample_s=scenario.outputs.ride_sample_s,
        out_dir=str(out) if out is not None else None,
    )
    if mem is not None:
        summary.series = {c: mem.column(c) for c in mem.columns}
    if out is not None:
        summary.files["timeseries"] = TIMESERIES_FILE
        if (out / LOG_FILE).exists():
            summary.files["log"] = LOG_FILE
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


def _end_stop_columns(variables: Mapping[str, Mapping[str, Any]]) -> dict[int, str]:
    """Cylinder number -> the 'unit.cylinder[i].end_stop' output watched for breakdowns (first unit having it)."""
    out: dict[int, str] = {}
    for u, vs in variables.items():
        for i in range(1, 7):
            v = vs.get(f"cylinder[{i}].end_stop")
            if v is not None and v.causality == "output" and i not in out:
                out[i] = f"{u}.cylinder[{i}].end_stop"
    return dict(sorted(out.items()))


def _write_log(out: Path, result: Any) -> Path | None:
    """The failure's full traceback into out/run.log (the one-line message stays for the user)."""
    import traceback

    err = result.error
    try:
        out.mkdir(parents=True, exist_ok=True)
        text = "".join(traceback.format_exception(type(err), err, err.__traceback__))
        path = out / LOG_FILE
        path.write_text(f"run {result.status} at t = {result.end_time_s:.9g} s after {result.steps} steps: "
                        f"{result.message}\n\n{text}", encoding="utf-8")
        return path
    except OSError:
        return None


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

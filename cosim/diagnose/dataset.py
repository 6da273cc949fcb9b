"""Load and check a measured bench-rig data set (experiment.yaml + one CSV per run).

Format: /work/shared/docs/bench-data.md. Signs and units as there: SI, displacement and
velocity compression positive (x = 0 at the gas pre-charge volume), force compression
positive (cylinder pushed into the beam), pressures absolute (Pa).

Every problem found is reported with the file and the row (1-based line number in the
CSV, the header being line 1) through ``cosim.errors.ScenarioError`` (exit code 2).
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from scipy.signal import savgol_filter

from cosim.errors import Problem, ScenarioError

__all__ = [
    "CylinderSpec",
    "GasSpec",
    "OilSpec",
    "PipeSpec",
    "FrictionSpec",
    "NoiseSpec",
    "Excitation",
    "RunSpec",
    "Experiment",
    "Run",
    "Dataset",
    "COLUMNS",
    "load_dataset",
    "load_experiment",
]

COLUMNS = ("time_s", "displacement_m", "velocity_m_s", "force_n", "p_gas_pa", "p_oil_pa")

_FROZEN = ConfigDict(frozen=True, extra="forbid")


class CylinderSpec(BaseModel):
    """Cylinder geometry (m)."""

    model_config = _FROZEN
    bore_m: float = Field(gt=0)
    rod_m: float = Field(gt=0)
    stroke_m: float = Field(gt=0)


class GasSpec(BaseModel):
    """Gas chamber: pre-charge (Pa abs) at x = 0, volume (m3), polytropic index (-)."""

    model_config = _FROZEN
    precharge_pressure_pa: float = Field(gt=0)
    precharge_volume_m3: float = Field(gt=0)
    polytropic_index: float = Field(ge=1.0, le=1.7)


class OilSpec(BaseModel):
    """Oil properties and the tank pressure (Pa abs)."""

    model_config = _FROZEN
    density_kg_m3: float = Field(gt=0)
    dynamic_viscosity_pa_s: float = Field(gt=0)
    tank_pressure_pa: float = Field(gt=0)


class PipeSpec(BaseModel):
    """Damping pipe between the oil chamber and the tank."""

    model_config = _FROZEN
    length_m: float = Field(gt=0)
    diameter_m: float = Field(gt=0)
    loss_coefficient_inflow: float = Field(ge=0)
    loss_coefficient_outflow: float = Field(ge=0)


class FrictionSpec(BaseModel):
    """Nominal LuGre values (paper Table 2)."""

    model_config = _FROZEN
    sigma0_n_m: float = Field(gt=0)
    sigma1_n_s_m: float = Field(ge=0)
    sigma2_n_s_m: float = Field(ge=0)
    static_force_n: float = Field(ge=0)
    coulomb_force_n: float = Field(ge=0)
    stribeck_velocity_m_s: float = Field(gt=0)


class NoiseSpec(BaseModel):
    """Sensor noise standard deviations."""

    model_config = _FROZEN
    force_n: float = Field(gt=0)
    pressure_pa: float = Field(gt=0)
    displacement_m: float = Field(ge=0)
    velocity_m_s: float = Field(ge=0)


class Excitation(BaseModel):
    """Shaker command x = A r(t) sin(2 pi f t), r a half-cosine ramp over ramp_periods."""

    model_config = _FROZEN
    kind: Literal["sine"]
    frequency_hz: float = Field(gt=0)
    amplitude_m: float = Field(gt=0)
    ramp_periods: float = Field(default=0.0, ge=0)


class RunSpec(BaseModel):
    """One run: its CSV file, when it was recorded, what drove it."""

    model_config = _FROZEN
    file: str
    recorded_order: int = Field(ge=0)
    excitation: Excitation


class Experiment(BaseModel):
    """experiment.yaml."""

    model_config = _FROZEN
    rig: str = ""
    cylinder: CylinderSpec
    gas: GasSpec
    oil: OilSpec
    pipe: PipeSpec
    friction: FrictionSpec
    ambient_pressure_pa: float = Field(gt=0)
    sample_rate_hz: float = Field(gt=0)
    sensor_noise_std: NoiseSpec
    runs: list[RunSpec] = Field(min_length=1)


class Run:
    """One measured run as arrays (SI), plus the acceleration estimated from velocity."""

    __slots__ = ("name", "order", "excitation", "t", "x", "v", "a", "force", "p_gas", "p_oil")

    def __init__(self, *, name, order, excitation, t, x, v, a, force, p_gas, p_oil):
        self.name = name
        self.order = order
        self.excitation = excitation
        self.t = t
        self.x = x
        self.v = v
        self.a = a
        self.force = force
        self.p_gas = p_gas
        self.p_oil = p_oil

    @property
    def n(self) -> int:
        return len(self.t)


class Dataset:
    """A checked data set: the experiment description and its runs in recorded order."""

    def __init__(self, *, path: Path, experiment: Experiment, runs: list[Run]):
        self.path = path
        self.experiment = experiment
        self.runs = runs

    @property
    def h(self) -> float:
        """Sample interval (s)."""
        return 1.0 / self.experiment.sample_rate_hz


def load_experiment(path: Path) -> Experiment:
    """Parse and validate experiment.yaml; every problem located by its field path."""
    try:
        raw = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(str(path), [Problem("", "experiment.yaml not found in the data set folder")]) from None
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        raise ScenarioError(str(path), [Problem("", f"not valid YAML: {exc}", line=None if line is None else line + 1)]) from None
    if not isinstance(raw, dict):
        raise ScenarioError(str(path), [Problem("", "must be a mapping with keys cylinder, gas, oil, pipe, friction, ...")])
    try:
        return Experiment.model_validate(raw)
    except ValidationError as exc:
        problems = [Problem(".".join(str(p) for p in e["loc"]), e["msg"]) for e in exc.errors()]
        raise ScenarioError(str(path), problems) from None


def _estimate_acceleration(v: np.ndarray, h: float) -> np.ndarray:
    """Acceleration (m/s2) from the measured velocity: Savitzky-Golay derivative.

    The window (~21 ms) suppresses the velocity sensor noise while keeping the phase of
    excitations up to ~10 Hz.
    """
    win = max(5, int(round(0.021 / h)) | 1)
    if len(v) <= win:
        return np.gradient(v, h)
    return savgol_filter(v, win, 3, deriv=1, delta=h)


def _load_csv(path: Path, h: float) -> dict[str, np.ndarray]:
    problems: list[Problem] = []
    try:
        with path.open() as fh:
            header = fh.readline().strip()
    except FileNotFoundError:
        raise ScenarioError(str(path), [Problem("", "run file listed in experiment.yaml does not exist")]) from None
    names = [c.strip() for c in header.split(",")]
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        hints = []
        for m in missing:
            stem = m.rsplit("_", 1)[0]
            near = [n for n in names if n.startswith(stem.split("_")[0]) and n not in COLUMNS]
            if near:
                hints.append(f"{m} (found {near[0]!r}: wrong unit suffix? values must be SI as {m})")
            else:
                hints.append(m)
        problems.append(Problem("line 1 (header)", f"missing column(s): {', '.join(hints)}; required: {', '.join(COLUMNS)}"))
        raise ScenarioError(str(path), problems)
    try:
        data = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=float, invalid_raise=False,
                             usecols=[names.index(c) for c in COLUMNS])
    except ValueError as exc:
        raise ScenarioError(str(path), [Problem("", f"cannot parse numbers: {exc}")]) from None
    # genfromtxt drops rows with the wrong field count when invalid_raise=False: count lines
    with path.open() as fh:
        n_lines = sum(1 for line in fh if line.strip()) - 1
    data = np.atleast_2d(data)
    if data.shape[0] != n_lines:
        raise ScenarioError(str(path), [Problem("", f"{n_lines - data.shape[0]} row(s) have the wrong number of fields (expected {len(names)})")])
    if data.shape[0] < 10:
        raise ScenarioError(str(path), [Problem("", f"only {data.shape[0]} data rows; a run needs many samples")])
    bad = ~np.isfinite(data)
    if bad.any():
        rows, cols = np.nonzero(bad)
        for r, c in list(zip(rows, cols))[:5]:
            problems.append(Problem(f"line {r + 2}", f"column {COLUMNS[c]}: not a finite number (NaN/empty)"))
        if len(rows) > 5:
            problems.append(Problem("", f"... {len(rows) - 5} more non-finite values"))
        raise ScenarioError(str(path), problems)
    cols = {c: data[:, i] for i, c in enumerate(COLUMNS)}
    t = cols["time_s"]
    dt = np.diff(t)
    off = np.nonzero(np.abs(dt - h) > 0.01 * h)[0]
    if len(off):
        r = off[0]
        problems.append(Problem(f"line {r + 3}", f"time_s jumps by {dt[r]:.6g} s from the previous row; rows must be evenly sampled at 1/sample_rate_hz = {h:.6g} s ({len(off)} uneven interval(s))"))
    # unit sanity: SI values of a cylinder rig of this size
    checks = [
        ("displacement_m", np.max(np.abs(cols["displacement_m"])), 1.0, "m (mm given?)"),
        ("velocity_m_s", np.max(np.abs(cols["velocity_m_s"])), 20.0, "m/s (mm/s given?)"),
        ("force_n", np.max(np.abs(cols["force_n"])), 1e6, "N (mN given?)"),
    ]
    for name, val, lim, unit in checks:
        if val > lim:
            problems.append(Problem(f"column {name}", f"max |value| {val:.4g} is implausible in {unit}; expected < {lim:g}"))
    for name in ("p_gas_pa", "p_oil_pa"):
        med = float(np.median(cols[name]))
        if not (2e3 < med < 1e8):
            problems.append(Problem(f"column {name}", f"median {med:.4g} is not an absolute pressure in Pa (bar or kPa given? expected ~1e5..1e7 Pa)"))
    if problems:
        raise ScenarioError(str(path), problems)
    return cols


def load_dataset(folder: str | Path) -> Dataset:
    """Load a data set folder: experiment.yaml and each run's CSV, checked.

    Returns a Dataset with runs sorted by recorded_order.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ScenarioError(str(folder), [Problem("", "data set must be a folder holding experiment.yaml and the run CSVs")])
    exp = load_experiment(folder / "experiment.yaml")
    h = 1.0 / exp.sample_rate_hz
    runs = []
    for spec in sorted(exp.runs, key=lambda r: r.recorded_order):
        cols = _load_csv(folder / spec.file, h)
        v = cols["velocity_m_s"]
        runs.append(Run(
            name=spec.file, order=spec.recorded_order, excitation=spec.excitation,
            t=cols["time_s"], x=cols["displacement_m"], v=v, a=_estimate_acceleration(v, h),
            force=cols["force_n"], p_gas=cols["p_gas_pa"], p_oil=cols["p_oil_pa"],
        ))
    return Dataset(path=folder, experiment=exp, runs=runs)

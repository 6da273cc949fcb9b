"""Load and check a measured bench-rig data set (experiment.yaml + one CSV per run).

Format: /work/shared/docs/bench-data.md. Signs and units as there: SI, displacement and
velocity compression positive (x = 0 at the gas pre-charge volume), force compression
positive (cylinder pushed into the beam), pressures absolute (Pa).

Every problem found is reported with the file and the row (1-based line number in the
CSV, the header being line 1) through ``cosim.errors.ScenarioError`` (exit code 2).
"""
from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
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
    "estimate_acceleration",
    "read_text_file",
]

COLUMNS = ("time_s", "displacement_m", "velocity_m_s", "force_n", "p_gas_pa", "p_oil_pa")

_FROZEN = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

# Bounds of what a data set may hold: far beyond any real bench recording, small enough
# that a hostile or broken file cannot exhaust memory (docs: README "Measured rig data").
MAX_YAML_BYTES = 1 << 20
MAX_YAML_NODES = 20_000  # after alias expansion
MAX_YAML_DEPTH = 40
MAX_CSV_BYTES = 256 << 20
MAX_RUNS = 200
RATE_TOLERANCE = 1e-3  # relative: declared sample_rate_hz against the time column


class CylinderSpec(BaseModel):
    """Cylinder geometry (m)."""

    model_config = _FROZEN
    bore_m: float = Field(gt=1e-3, le=1.0)
    rod_m: float = Field(gt=0, le=1.0)
    stroke_m: float = Field(gt=1e-3, le=10.0)

    @model_validator(mode="after")
    def _rod_inside_bore(self):
        if self.rod_m >= self.bore_m:
            raise ValueError(f"rod_m {self.rod_m:g} must be smaller than bore_m {self.bore_m:g} (the oil annulus)")
        return self


class GasSpec(BaseModel):
    """Gas chamber: pre-charge (Pa abs) at x = 0, volume (m3), polytropic index (-)."""

    model_config = _FROZEN
    precharge_pressure_pa: float = Field(gt=1e4, le=1e9)
    precharge_volume_m3: float = Field(gt=1e-8, le=1.0)
    polytropic_index: float = Field(ge=1.0, le=1.7)


class OilSpec(BaseModel):
    """Oil properties and the tank pressure (Pa abs)."""

    model_config = _FROZEN
    density_kg_m3: float = Field(ge=100.0, le=5000.0)
    dynamic_viscosity_pa_s: float = Field(ge=1e-5, le=10.0)
    tank_pressure_pa: float = Field(ge=1e3, le=1e8)


class PipeSpec(BaseModel):
    """Damping pipe between the oil chamber and the tank."""

    model_config = _FROZEN
    length_m: float = Field(gt=1e-4, le=100.0)
    diameter_m: float = Field(gt=1e-4, le=0.5)
    loss_coefficient_inflow: float = Field(ge=0, le=100.0)
    loss_coefficient_outflow: float = Field(ge=0, le=100.0)


class FrictionSpec(BaseModel):
    """Nominal LuGre values (paper Table 2)."""

    model_config = _FROZEN
    sigma0_n_m: float = Field(ge=1e2, le=1e10)
    sigma1_n_s_m: float = Field(ge=0, le=1e6)
    sigma2_n_s_m: float = Field(ge=0, le=1e6)
    static_force_n: float = Field(gt=0, le=1e6, description="> 0: the Stribeck curve g(v) must stay positive")
    coulomb_force_n: float = Field(gt=0, le=1e6)
    stribeck_velocity_m_s: float = Field(ge=1e-5, le=10.0)


class NoiseSpec(BaseModel):
    """Sensor noise standard deviations."""

    model_config = _FROZEN
    force_n: float = Field(gt=0, le=1e6)
    pressure_pa: float = Field(gt=0, le=1e8)
    displacement_m: float = Field(ge=0, le=1.0)
    velocity_m_s: float = Field(ge=0, le=100.0)


class Excitation(BaseModel):
    """Shaker command x = A r(t) sin(2 pi f t), r a half-cosine ramp over ramp_periods."""

    model_config = _FROZEN
    kind: Literal["sine"]
    frequency_hz: float = Field(gt=0, le=1e3)
    amplitude_m: float = Field(gt=0, le=10.0)
    ramp_periods: float = Field(default=0.0, ge=0, le=1e3)


class RunSpec(BaseModel):
    """One run: its CSV file, when it was recorded, what drove it."""

    model_config = _FROZEN
    file: str = Field(max_length=255)
    recorded_order: int = Field(ge=0, le=1_000_000)
    excitation: Excitation


class Experiment(BaseModel):
    """experiment.yaml."""

    model_config = _FROZEN
    rig: str = Field(default="", max_length=1000)
    cylinder: CylinderSpec
    gas: GasSpec
    oil: OilSpec
    pipe: PipeSpec
    friction: FrictionSpec
    ambient_pressure_pa: float = Field(ge=1e3, le=1e7)
    sample_rate_hz: float = Field(ge=1.0, le=1e6)
    sensor_noise_std: NoiseSpec
    runs: list[RunSpec] = Field(min_length=1, max_length=MAX_RUNS)

    @model_validator(mode="after")
    def _gas_room_inside_stroke(self):
        room = self.gas.precharge_volume_m3 / (math.pi / 4 * self.cylinder.bore_m**2)
        if room >= self.cylinder.stroke_m:
            raise ValueError(f"gas.precharge_volume_m3 {self.gas.precharge_volume_m3:g} fills {room:g} m of the bore, "
                             f"more than cylinder.stroke_m {self.cylinder.stroke_m:g}: the piston would have no room")
        return self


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


def read_text_file(path: Path, what: str, max_bytes: int) -> str:
    """A file's text, checked: it exists, is a file, is at most max_bytes, is UTF-8.

    what: how the error names the file's role. Problems raise ScenarioError naming path
    (and the line of a byte that is not UTF-8).
    """
    if path.is_dir():
        raise ScenarioError(str(path), [Problem("", f"is a folder; expected the {what} file")])
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise ScenarioError(str(path), [Problem("", f"{what} is {size} bytes; at most {max_bytes} bytes are read")])
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(str(path), [Problem("", f"{what} does not exist")]) from None
    except OSError as exc:
        raise ScenarioError(str(path), [Problem("", f"cannot read the {what}: {exc.strerror or exc}")]) from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise ScenarioError(str(path), [Problem("", f"byte 0x{raw[exc.start]:02x} is not UTF-8 text; save the file as UTF-8 (plain ASCII numbers)",
                                                line=line)]) from None


def _yaml_size(node, depth=0, memo=None):
    """Nodes of a composed YAML document after alias expansion (aliases share node objects)."""
    memo = {} if memo is None else memo
    if depth > MAX_YAML_DEPTH:
        raise _YamlTooBig(f"nested deeper than {MAX_YAML_DEPTH} levels", node)
    key = id(node)
    if key in memo:
        return memo[key]
    n = 1
    if isinstance(node, yaml.SequenceNode):
        for child in node.value:
            n += _yaml_size(child, depth + 1, memo)
    elif isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            n += _yaml_size(k, depth + 1, memo) + _yaml_size(v, depth + 1, memo)
    if n > MAX_YAML_NODES:
        raise _YamlTooBig(f"more than {MAX_YAML_NODES} values after expanding aliases", node)
    memo[key] = n
    return n


class _YamlTooBig(Exception):
    def __init__(self, what, node):
        super().__init__(what)
        self.what = what
        self.line = node.start_mark.line + 1 if node.start_mark else None


def _load_bounded_yaml(text: str, path: Path):
    """yaml.safe_load with bounds on nesting depth and on the size after alias expansion."""
    loader = None
    try:
        loader = yaml.SafeLoader(text)  # its reader already refuses control characters
        node = loader.get_single_node()
        if node is None:
            return None
        _yaml_size(node)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = getattr(mark, "line", None)
        if line is None and isinstance(getattr(exc, "position", None), int):  # ReaderError: bad character
            line = text[:exc.position].count("\n")
        raise ScenarioError(str(path), [Problem("", f"not valid YAML: {exc}", line=None if line is None else line + 1)]) from None
    except _YamlTooBig as exc:
        raise ScenarioError(str(path), [Problem("", f"too large: {exc.what} (an experiment.yaml needs a few hundred)", line=exc.line)]) from None
    except RecursionError:
        raise ScenarioError(str(path), [Problem("", f"nested too deeply (more than {MAX_YAML_DEPTH} levels)")]) from None
    finally:
        if loader is not None:
            loader.dispose()


def load_experiment(path: Path) -> Experiment:
    """Parse and validate experiment.yaml; every problem located by its field path."""
    if not path.exists() and not path.is_symlink():
        raise ScenarioError(str(path), [Problem("", "experiment.yaml not found in the data set folder")])
    raw = _load_bounded_yaml(read_text_file(path, "experiment.yaml", MAX_YAML_BYTES), path)
    if not isinstance(raw, dict):
        raise ScenarioError(str(path), [Problem("", "must be a mapping with keys cylinder, gas, oil, pipe, friction, ...")])
    try:
        return Experiment.model_validate(raw)
    except ValidationError as exc:
        problems = [Problem(".".join(str(p) for p in e["loc"]) or "(top level)", e["msg"]) for e in exc.errors()[:20]]
        if len(exc.errors()) > 20:
            problems.append(Problem("", f"... {len(exc.errors()) - 20} more problem(s)"))
        raise ScenarioError(str(path), problems) from None


def estimate_acceleration(v: np.ndarray, h: float) -> np.ndarray:
    """Acceleration (m/s2) from the measured velocity: Savitzky-Golay derivative.

    The window (~21 ms) suppresses the velocity sensor noise while keeping the phase of
    excitations up to ~10 Hz.
    """
    win = max(5, int(round(0.021 / h)) | 1)
    if len(v) <= win:
        return np.gradient(v, h)
    return savgol_filter(v, win, 3, deriv=1, delta=h)


def _parse_rows(path: Path, lines: list[str], ncol: int) -> np.ndarray:
    """The data rows as floats; on a bad row, problems naming the first few lines."""
    body = "\n".join(lines[1:])
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", dtype=float, ndmin=2)
        if data.shape[1] == ncol:
            return data
    except ValueError:
        pass
    problems: list[Problem] = []
    bad = 0
    for k, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        why = None
        if len(fields) != ncol:
            why = f"{len(fields)} field(s), the header has {ncol}"
        else:
            for name, f in zip(lines[0].split(","), fields):
                try:
                    float(f)
                except ValueError:
                    why = f"column {name.strip()}: {f.strip()[:20]!r} is not a number"
                    break
        if why:
            bad += 1
            if len(problems) < 5:
                problems.append(Problem(f"line {k}", why))
    if bad > len(problems):
        problems.append(Problem("", f"... {bad - len(problems)} more bad row(s)"))
    if not problems:
        problems.append(Problem("", "cannot parse the rows as comma-separated numbers"))
    raise ScenarioError(str(path), problems)


def _load_csv(path: Path, h: float, exp_path: Path | None = None) -> dict[str, np.ndarray]:
    problems: list[Problem] = []
    text = read_text_file(path, "run file listed in experiment.yaml", MAX_CSV_BYTES)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise ScenarioError(str(path), [Problem("line 1 (header)", f"empty file; required header: {','.join(COLUMNS)}")])
    header = lines[0].strip()
    names = [c.strip() for c in header.split(",")]
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        hints = []
        for m in missing:
            stem = m.rsplit("_", 1)[0]
            near = [n for n in names if n.startswith(stem.split("_")[0]) and n not in COLUMNS]
            if near:
                hints.append(f"{m} (found {near[0][:40]!r}: wrong unit suffix? values must be SI as {m})")
            else:
                hints.append(m)
        problems.append(Problem("line 1 (header)", f"missing column(s): {', '.join(hints)}; required: {', '.join(COLUMNS)}"))
        raise ScenarioError(str(path), problems)
    dup = sorted({c for c in COLUMNS if names.count(c) > 1})
    if dup:
        raise ScenarioError(str(path), [Problem("line 1 (header)", f"column(s) named twice: {', '.join(dup)}")])
    all_data = _parse_rows(path, lines, len(names))
    data = all_data[:, [names.index(c) for c in COLUMNS]]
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
    step = float(np.median(dt))
    if not abs(step - h) <= RATE_TOLERANCE * h:
        where = str(exp_path) if exp_path is not None else "experiment.yaml"
        rate = f"{1.0 / step:.6g} Hz" if step > 0 else "not increasing"
        raise ScenarioError(where, [Problem(
            "sample_rate_hz", f"declared {1.0 / h:.6g} Hz, but {path.name} is sampled at {rate} "
            f"(median time_s step {step:.6g} s); sample_rate_hz must match the time column within {RATE_TOLERANCE:.1%}")])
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


def _run_path(folder: Path, exp_path: Path, i: int, name: str) -> Path:
    """The run file inside the data set folder (no absolute path, no way out of it)."""
    rel = Path(name)
    if not name.strip() or rel.is_absolute() or ".." in rel.parts:
        raise ScenarioError(str(exp_path), [Problem(f"runs.{i}.file", f"{name!r}: must be a file name relative to the data set folder, inside it")])
    return folder / rel


def load_dataset(folder: str | Path) -> Dataset:
    """Load a data set folder: experiment.yaml and each run's CSV, checked.

    Returns a Dataset with runs sorted by recorded_order.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ScenarioError(str(folder), [Problem("", "data set must be a folder holding experiment.yaml and the run CSVs")])
    exp_path = folder / "experiment.yaml"
    exp = load_experiment(exp_path)
    h = 1.0 / exp.sample_rate_hz
    paths = [_run_path(folder, exp_path, i, spec.file) for i, spec in enumerate(exp.runs)]
    seen: dict[str, int] = {}
    for i, spec in enumerate(exp.runs):
        if spec.file in seen:
            raise ScenarioError(str(exp_path), [Problem(f"runs.{i}.file", f"{spec.file!r} is already run {seen[spec.file]}; each run needs its own file")])
        seen[spec.file] = i
    runs = []
    order = sorted(range(len(exp.runs)), key=lambda i: exp.runs[i].recorded_order)
    for i in order:
        spec = exp.runs[i]
        cols = _load_csv(paths[i], h, exp_path)
        v = cols["velocity_m_s"]
        runs.append(Run(
            name=spec.file, order=spec.recorded_order, excitation=spec.excitation,
            t=cols["time_s"], x=cols["displacement_m"], v=v, a=estimate_acceleration(v, h),
            force=cols["force_n"], p_gas=cols["p_gas_pa"], p_oil=cols["p_oil_pa"],
        ))
    return Dataset(path=folder, experiment=exp, runs=runs)

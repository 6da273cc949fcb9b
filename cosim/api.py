"""The public Python API: load or build a scenario, override values, run, read the results.

In the habit of FMPy's ``simulate_fmu`` (one call, results back)::

    import cosim

    res = cosim.simulate("scenarios/trapezoid.yaml",
                         set={"master.end_time_s": 4.0, "units.hydraulics.parameters.pipe_diameter": 0.008})
    res.ok, res.status, res.message          # 'ok' / 'diverged' / 'failed' / 'interrupted'
    res.summary["EF"]                        # the summary.json dict (EF, crest factors, breakdowns, ...)
    df = res.timeseries                      # pandas DataFrame, index 'time' (s), one column per 'unit.variable'
    df["chassis.hull.z"].plot()

A scenario may be a file, a dict in the YAML's shape (relative paths against ``base_dir``)
or a :class:`cosim.scenario.Scenario` (``cosim.load_scenario(path).with_overrides({...})``).
Bad input raises :class:`cosim.errors.ScenarioError` (every problem located) before
anything runs; a run that starts and fails returns with ``ok`` False and what it computed
(``res.raise_for_status()`` raises :class:`cosim.errors.RunFailed` then). Units, signs:
SI and those of docs/architecture.md; a vendor FMU's parameters in its own units.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

__all__ = ["simulate", "Simulation", "as_scenario"]


def as_scenario(scenario: Any, *, set: Mapping[str, Any] | None = None, base_dir: str | Path | None = None) -> Any:
    """A validated Scenario from a path, a dict or a Scenario, with dotted overrides applied."""
    from cosim.scenario import Scenario, load_scenario, scenario_from_dict

    if isinstance(scenario, (str, Path)):
        sc = load_scenario(scenario)
    elif isinstance(scenario, Mapping):
        sc = scenario_from_dict(dict(scenario), base_dir=base_dir)
    elif isinstance(scenario, Scenario):
        sc = scenario
    else:
        from cosim.errors import BadInput

        raise BadInput(f"a scenario is a YAML file, a dict or a cosim.scenario.Scenario, not {type(scenario).__name__}")
    return sc.with_overrides(dict(set)) if set else sc


@dataclass
class Simulation:
    """One run's results: status, the summary (summary.json's dict), the time series.

    timeseries: a pandas DataFrame indexed by time (s) with the recorded columns
    ('unit.variable', SI); summary: EF, CF_BA .. CF_PA, peak_bounce_acc (m/s2),
    breakdowns, simulated/wall time (s), master settings, energy residual (J), files;
    run: the cosim.run.RunSummary behind it; scenario: the Scenario that ran.
    """

    scenario: Any
    run: Any
    timeseries: Any = None
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> str:
        return self.run.status

    @property
    def ok(self) -> bool:
        return self.run.ok

    @property
    def message(self) -> str:
        return self.run.message

    def raise_for_status(self) -> "Simulation":
        """Self if the run is ok, else RunFailed with its message."""
        if not self.ok:
            from cosim.errors import RunFailed

            raise RunFailed(f"run {self.status} at t = {self.run.simulated_time_s:.6g} s: {self.message}")
        return self


def simulate(
    scenario: Any,
    *,
    set: Mapping[str, Any] | None = None,
    out_dir: str | Path | None = None,
    outputs: Sequence[str] | None = None,
    units: Mapping[str, Any] | None = None,
    base_dir: str | Path | None = None,
    progress: bool = False,
    plots: bool = False,
) -> Simulation:
    """Run a scenario and return its results (module docstring).

    scenario: YAML file, dict or Scenario; set: dotted overrides ({"master.end_time_s": 4.0});
    out_dir: also write timeseries.parquet, summary.json (and plots if ``plots``) there (None:
    nothing written); outputs: the recorded 'unit.variable' patterns (default: the
    scenario's); units: ready-made units by name in place of the scenario's entries (custom
    Python units); base_dir: relative paths of a dict scenario; progress: a progress bar.
    """
    import pandas as pd

    from cosim.run import run_scenario

    sc = as_scenario(scenario, set=set, base_dir=base_dir)
    if outputs is not None:
        sc = sc.with_overrides({"outputs.variables": list(outputs)})
    r = run_scenario(sc, out_dir, units=units, progress=progress, plots=plots, keep_series=True)
    df = pd.DataFrame(r.series).set_index("time") if r.series else pd.DataFrame()
    return Simulation(scenario=sc, run=r, timeseries=df, summary=r.as_dict())

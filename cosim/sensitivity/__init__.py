"""Global sensitivity of the ride results to the choices the paper leaves open, and the
paper configuration fitted to a chosen set of its statements (issue 13).

spec: the study file; study: its cases and outputs; analysis: SALib designs and indices;
fit: the surrogate-assisted search; execute: running the stages on dask, resumable;
report: tables and plots; runner: the co-simulation as a case runner.
"""
from cosim.sensitivity.execute import StudyOutcome, plan, run_study
from cosim.sensitivity.spec import SensitivitySpec, load_spec, parse_spec
from cosim.sensitivity.study import Study

__all__ = ["SensitivitySpec", "Study", "StudyOutcome", "load_spec", "parse_spec", "plan", "run_study"]

"""Parameter sweeps: sweep files, their expansion into cases, execution on dask.distributed."""
from cosim.sweep.execute import CaseRunner, SweepOutcome, local_client, run_case, run_sweep
from cosim.sweep.expand import Case, case_id, expand, expand_file, get_path, set_path
from cosim.sweep.results import METRIC_COLUMNS, ResultStore, read_results
from cosim.sweep.spec import SweepSpec, load_sweep, parse_sweep

__all__ = [
    "Case",
    "CaseRunner",
    "METRIC_COLUMNS",
    "ResultStore",
    "SweepOutcome",
    "SweepSpec",
    "case_id",
    "expand",
    "expand_file",
    "get_path",
    "load_sweep",
    "local_client",
    "parse_sweep",
    "read_results",
    "run_case",
    "run_sweep",
    "set_path",
]

"""Small case runners for the sweep machinery tests (stand-ins for cosim.run.run_scenario).

Each takes (scenario data, output folder) like the real one and returns a summary dict.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

__all__ = ["base_scenario", "always_die_on_3mm_runner", "analytic_ef", "echo_runner", "fail_on_3mm_runner",
           "die_once_runner", "slow_runner", "stamp_runner"]


def analytic_ef(d: float, length: float) -> float:
    """A closed form with the paper's shape (steep fall with d, slight rise after)."""
    return 1.0 + 2e-5 / d**2 + 100.0 * d + 0.1 * length


def _params(data: dict) -> dict:
    return data["units"]["hydraulics"]["parameters"]


def echo_runner(data: dict, out_dir: Path) -> dict:
    """Summary from the parameters it was given; writes a trace file."""
    p = _params(data)
    (out_dir / "trace.txt").write_text(json.dumps(p))
    ef = analytic_ef(p["pipe_diameter"], p["pipe_length"])
    return {"EF": ef, "CF_BA": ef / 4, "CF_BD": 1.5, "CF_AA": 2.0, "CF_PA": 1.25,
            "peak_bounce_acc": 3.0 * p["pipe_diameter"], "breakdowns": [{"cylinder": 4, "t": 12.21, "stop": 1}],
            "simulated_time_s": data["master"]["end_time_s"], "status": "ok", "pid": os.getpid()}


def fail_on_3mm_runner(data: dict, out_dir: Path) -> dict:
    """Raises for d = 3 mm, else like echo_runner."""
    if _params(data)["pipe_diameter"] == 0.003:
        raise ValueError("pipe too narrow for this test\nsecond line")
    return echo_runner(data, out_dir)


def stamp_runner(data: dict, out_dir: Path) -> dict:
    """echo_runner plus a unique stamp (pid, ns) to tell runs of the same case apart."""
    s = echo_runner(data, out_dir)
    stamp = f"{os.getpid()}-{time.time_ns()}"
    (out_dir / "stamp.txt").write_text(stamp)
    s["stamp"] = stamp
    return s


def slow_runner(data: dict, out_dir: Path) -> dict:
    """echo_runner after 0.2 s per mm of pipe diameter (cases finish one after another)."""
    time.sleep(200.0 * _params(data)["pipe_diameter"])
    return echo_runner(data, out_dir)


def die_once_runner(data: dict, out_dir: Path) -> dict:
    """Kills its own worker process the first time (marker file absent), then succeeds."""
    marker = Path(data["marker"])
    if not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(17)
    return echo_runner(data, out_dir)


# A real scenario (test_fake_base_is_a_valid_scenario validates it against the schema), so
# the paths the sweep tests address are the ones a user's sweep file would.
_BASE = {
    "units": {
        "hydraulics": {"type": "fmu", "path": "builtin",
                       "parameters": {"pipe_diameter": 0.0075, "pipe_length": 0.5, "gas_chamber_length": 0.085}},
        "chassis": {"type": "pybullet", "track": "band"},
    },
    "road": {"type": "trapezoid"},
    "master": {"end_time_s": 20.0, "macro_step_s": 0.001},
}


def base_scenario() -> dict:
    """A fresh copy of a small scenario-shaped mapping."""
    import copy

    return copy.deepcopy(_BASE)


def always_die_on_3mm_runner(data: dict, out_dir: Path) -> dict:
    """Kills its worker every time for d = 3 mm, else like echo_runner."""
    if _params(data)["pipe_diameter"] == 0.003:
        os._exit(17)
    return echo_runner(data, out_dir)

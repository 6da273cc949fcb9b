"""The paper's case against the per-cylinder case on the trapezoid: one FMU of the circuit (builtin)
against six instances of the one-strut vendor FMU (fmus/examples/one_strut.c); prints JSON.

Runs scenarios/trapezoid.yaml and scenarios/per-cylinder.yaml (the strut FMU compiled into
a temp folder, the YAML copied next to it) with the same end time, and compares on the
common time grid (both 0.5 ms): hull heave z (mm) and pitch (mrad) as RMS and largest
difference, the front cylinder's force (N), the sum of the six forces at rest before the
barrier (t = 1.5 .. 2.0 s, N), EF and the breakdowns of each, and the wall times.
The two are different models (the builtin circuit: pipes into a common line,
accumulators, LuGre friction, end stops; the strut: its own gas spring, a linear damper,
end stops), so the differences measure the models, not the coupling.

Usage: python bench/bench_swap.py [--end-time 14]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "vendor"))

__all__ = ["main"]


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a * a)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--end-time", type=float, default=14.0)
    a = ap.parse_args(argv)
    import cosim
    from vendor_fmus import build_one_strut

    over = {"master.end_time_s": a.end_time}
    with tempfile.TemporaryDirectory(prefix="bench_swap_") as d:
        (Path(d) / "fmus").mkdir()
        build_one_strut(Path(d) / "fmus")
        shutil.copy(ROOT / "scenarios" / "per-cylinder.yaml", Path(d) / "per-cylinder.yaml")
        builtin = cosim.simulate(ROOT / "scenarios" / "trapezoid.yaml", set=over)
        swapped = cosim.simulate(Path(d) / "per-cylinder.yaml", set=over)
    out: dict = {"bench": "swap", "end_time_s": a.end_time, "load_1min": os.getloadavg()[0]}
    for name, r in (("builtin", builtin), ("per_cylinder", swapped)):
        out[name] = {"status": r.status, "EF": r.summary["EF"], "wall_time_s": round(r.run.wall_time_s, 2),
                     "breakdown_episodes": len(r.summary["breakdown_episodes"]),
                     "max_abs_hull_z_mm": round(1e3 * float(r.timeseries["chassis.hull.z"].abs().max()), 2)}
    b, s = builtin.timeseries, swapped.timeseries
    n = min(len(b), len(s))
    b, s = b.iloc[:n], s.iloc[:n]
    assert np.allclose(b.index.to_numpy(), s.index.to_numpy())
    dz = 1e3 * (s["chassis.hull.z"].to_numpy() - b["chassis.hull.z"].to_numpy())
    dp = 1e3 * (s["chassis.hull.pitch"].to_numpy() - b["chassis.hull.pitch"].to_numpy())
    f_b = b["hydraulics.cylinder[1].force"].to_numpy()
    f_s = s["strut1.cylinder[1].force"].to_numpy()
    rest = (b.index >= 1.5) & (b.index <= 2.0)
    out["hull_z_mm"] = {"rms_difference": round(_rms(dz), 3), "max_difference": round(float(np.max(np.abs(dz))), 3)}
    out["hull_pitch_mrad"] = {"rms_difference": round(_rms(dp), 3),
                              "max_difference": round(float(np.max(np.abs(dp))), 3)}
    out["cylinder_1_force_N"] = {"rms_difference": round(_rms(f_s - f_b), 1),
                                 "peak_builtin": round(float(np.max(f_b)), 1), "peak_swapped": round(float(np.max(f_s)), 1)}
    out["sum_of_forces_at_rest_N"] = {
        "builtin": round(float(np.mean(sum(b[f"hydraulics.cylinder[{i}].force"].to_numpy()[rest] for i in range(1, 7)))), 1),
        "per_cylinder": round(float(np.mean(sum(s[f"strut{i}.cylinder[{i}].force"].to_numpy()[rest]
                                                for i in range(1, 7)))), 1)}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

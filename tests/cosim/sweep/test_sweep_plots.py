"""Sweep plots: one PNG per metric with data, x = the first numeric swept path (a
string-valued path such as the track model becomes the line label)."""
from __future__ import annotations

import csv

from cosim.sweep.plots import plot_sweep
from cosim.sweep.results import csv_columns


def test_plots_with_a_string_and_a_numeric_swept_path(tmp_path):
    paths = ["units.chassis.track", "units.hydraulics.parameters.gas_chamber_length"]
    with (tmp_path / "sweep.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=csv_columns(paths))
        w.writeheader()
        for track in ("band", "chain"):
            for L in (0.085, 0.11):
                w.writerow({paths[0]: track, paths[1]: repr(L), "scenario": "trapezoid", "EF": repr(100 * L),
                            "status": "ok", "case": f"{track}-{L}"})
        w.writerow({paths[0]: "chain", paths[1]: "0.2", "scenario": "trapezoid", "status": "ValueError: x", "case": "bad"})
    files = plot_sweep(tmp_path, paths)
    assert [f.name for f in files] == ["EF.png"]  # only EF has data; the failed row is left out
    assert files[0].stat().st_size > 1000

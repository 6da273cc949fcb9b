"""The README's headline finding on the measured data set ../shared/data/bench-rig.

The data are read from the shared folder at test time (CI checks ../shared out beside
the clone; nothing of them is copied here). What the data's cause is, is not known to
the tests; checked: the diagnosis names `gas_heat_transfer` on the first 4 s of every
run (default suite) and on the whole data set (slow), and the two agree: the
time constant's 95 % interval from the first 4 s of each run and from the whole runs
overlap (an interval that did not describe its uncertainty would not).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from cosim.diagnose.dataset import Dataset, Run, load_dataset
from cosim.diagnose.engine import diagnose

BENCH_RIG = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "bench-rig"


def _load():
    assert (BENCH_RIG / "experiment.yaml").is_file(), f"the shared data set is missing: {BENCH_RIG}"
    return load_dataset(BENCH_RIG)


def _first(ds: Dataset, seconds: float) -> Dataset:
    """The data set with each run cut to its first ``seconds``."""
    n = int(round(seconds / ds.h)) + 1
    runs = [Run(name=r.name, order=r.order, excitation=r.excitation, t=r.t[:n], x=r.x[:n], v=r.v[:n], a=r.a[:n],
                force=r.force[:n], p_gas=r.p_gas[:n], p_oil=r.p_oil[:n]) for r in ds.runs]
    return Dataset(path=ds.path, experiment=ds.experiment, runs=runs)


def _tau(result):
    fr = result.chosen["fit"]
    assert fr.identifiable["gas_thermal_time_constant_s"]
    return fr.intervals["gas_thermal_time_constant_s"]


@pytest.fixture(scope="module")
def first_half():
    return diagnose(_first(_load(), 4.0))


def test_bench_rig_first_half_cause_is_gas_heat_transfer(first_half):
    r = first_half
    assert r.cause == "gas_heat_transfer", [(c["name"], c["gain"], c["criterion"]) for c in r.candidates]
    assert r.chosen["gain"] > 0.5  # the paper's model misses most of what the rig shows
    lo, hi = _tau(r)
    assert 0.0 < lo < hi < 10 * lo


@pytest.mark.slow
def test_bench_rig_whole_runs_agree_with_the_first_half(first_half):
    r = diagnose(_load())
    assert r.cause == "gas_heat_transfer"
    lo, hi = _tau(r)
    lo6, hi6 = _tau(first_half)
    assert lo <= hi6 and lo6 <= hi, ((lo, hi), (lo6, hi6))

"""Hidden-effect tests: an independent rig model hides one effect, `cosim diagnose` must name it.

The data come from tests/cosim/diagnose/independent_rig.py, a separately written model of
the bench (scipy LSODA in continuous time on its own state variables, its own gas,
friction, pipe and oil code; it imports nothing of cosim.diagnose or fmus.physics),
driven by the exact shaker motion, with one effect at a size a real rig shows, random
off-nominal friction and pre-charge, and the stated sensor noise on every channel,
including the displacement and velocity the diagnosis is driven by. The diagnosis runs
through the CLI and is not told the effect; the checks are against the generator's
truth: the cause, and the effect's own parameter (for `none`: the pre-charge and the
polytropic index) inside its reported 95 % interval widened twofold about the value, an
event of probability 99.99 % if the interval is what it claims; how often the 95 %
intervals themselves hold the truth over many data sets is measured by
bench/study_diagnose_coverage.py (a single set misses one in twenty by design).
"""
from __future__ import annotations

import json

import pytest
from independent_rig import BENCH_RUNS, EFFECTS, draw_truth, write_dataset

from cosim.cli import main


def _diagnose(tmp_path, seed, effect, duration_s, runs=BENCH_RUNS, report=False):
    data = tmp_path / "data"
    truth = draw_truth(seed, effect)
    write_dataset(data, truth, seed=seed, runs=runs, duration_s=duration_s)
    out = tmp_path / "diag.json"
    extra = ["--report", str(tmp_path / "report")] if report else []
    assert main(["diagnose", str(data), "--json", str(out), "--quiet", *extra]) == 0
    return json.loads(out.read_text()), truth


def _inside_twice(p, true):
    """true within the 95 % interval stretched to twice its extent on each side of the value."""
    lo, hi = p["interval95"]
    v = p["value"]
    return v - 2 * (v - lo) <= true <= v + 2 * (hi - v)


def _check(d, truth):
    effect = truth.effect
    assert d["cause"] == effect, (effect, [(c["name"], c["heldout_error"], c["criterion"], c["heldout_z"]) for c in d["candidates"]])
    assert {c["name"] for c in d["candidates"]} == set(EFFECTS) - {"none"}
    assert d["model_runs"] < 40000 / 10  # far fewer than the paper's GA (200 x 200)
    if effect == "none":
        assert d["baseline"]["heldout_error"] < 1.1  # at the sensor noise (1.0)
        assert d["gain"] == 0.0
        named = d["baseline"]["parameters"]
        for name in ("gas_precharge_pressure_pa", "polytropic_index"):
            assert named[name]["identifiable"]
            assert _inside_twice(named[name], truth[name]), (name, named[name], truth[name])
        return
    assert d["gain"] > 0.0
    assert d["extended"]["heldout_error"] < d["baseline"]["heldout_error"]
    own = [n for n in d["extended"]["parameters"] if n not in d["baseline"]["parameters"]]
    assert own
    for name in own:
        p = d["extended"]["parameters"][name]
        assert p["identifiable"], (name, p)
        assert _inside_twice(p, truth[name]), (name, p, truth[name])


# default suite: three runs spanning the bench's range, 6 s each; no effect, and the effect
# whose form the baseline's friction imitates best (gas_heat_transfer is found in the
# default suite by the FMU round trip and on the measured data set)
@pytest.mark.parametrize("seed,effect", [(201, "none"), (203, "mount_compliance")])
def test_hidden_effect_found_default(tmp_path, seed, effect):
    runs = ((0.5, 0.045), (2.0, 0.015), (4.0, 0.006))
    d, truth = _diagnose(tmp_path, seed, effect, duration_s=6.0, runs=runs, report=(effect == "none"))
    _check(d, truth)
    if effect == "none":
        md = (tmp_path / "report" / "report.md").read_text()
        assert "Cause: `none`" in md and "95 % interval" in md
        for png in ("evidence", "force_displacement", "force_velocity", "gas_pressure_volume", "residuals_vs_motion"):
            assert (tmp_path / "report" / f"{png}.png").stat().st_size > 1000


@pytest.mark.slow
@pytest.mark.parametrize("seed", list(range(300, 314)))
def test_hidden_effect_found_every_effect(tmp_path, seed):
    effect = EFFECTS[seed % len(EFFECTS)]
    _check(*_diagnose(tmp_path, seed, effect, duration_s=12.0))

"""Hidden-effect tests: a generator hides one effect, `cosim diagnose` must name it.

The generator (cosim.diagnose.synthetic) simulates the rig with one extension switched on
(random parameters in a plausible range, picked by the seed together with the effect),
off-nominal friction and pre-charge, at 5 kHz (a finer step than the diagnosis' 1 kHz),
adds sensor noise and writes a data set in the bench format. The diagnosis is run through
the CLI and is not told the effect; the check is against the generator's truth. `none`
data sets hold only noise and off-nominal friction/pre-charge.
"""
from __future__ import annotations

import json

import pytest

from cosim.cli import main
from cosim.diagnose.synthetic import HIDDEN_CHOICES, hidden_effect_for_seed, true_parameters, write_dataset
from cosim.diagnose.rig import EXTENSION_PARAMETERS


def _diagnose(tmp_path, seed, duration_s, report=False):
    data = tmp_path / "data"
    write_dataset(data, seed=seed, duration_s=duration_s)
    out = tmp_path / "diag.json"
    extra = ["--report", str(tmp_path / "report")] if report else []
    assert main(["diagnose", str(data), "--json", str(out), "--quiet", *extra]) == 0
    return json.loads(out.read_text())


def _check(d, seed):
    truth = hidden_effect_for_seed(seed)
    assert d["cause"] == truth, (truth, [(c["name"], c["heldout_error"], c["criterion"], c["heldout_z"]) for c in d["candidates"]])
    assert {c["name"] for c in d["candidates"]} == set(HIDDEN_CHOICES) - {"none"}
    # far fewer model runs than the paper's GA (200 x 200)
    assert d["model_runs"] < 40000 / 10
    if truth == "none":
        # the calibrated baseline reaches the sensor noise (normalised error ~ 1) ...
        assert d["baseline"]["heldout_error"] < 1.1
        assert d["gain"] == 0.0
        # ... with the generator's pre-charge, index and friction plateau recovered
        tp = true_parameters(seed, truth)
        for name, tol in (("gas_precharge_pressure_pa", 0.002), ("polytropic_index", 0.005),
                          ("lugre_fs", 0.03), ("lugre_fc", 0.03), ("lugre_vs", 0.05)):
            assert abs(d["baseline"]["parameters"][name]["value"] / getattr(tp, name) - 1) < tol, name
        return
    assert d["gain"] > 0.0
    assert d["extended"]["heldout_error"] < d["baseline"]["heldout_error"]
    # the extension's own parameter is recovered: its 95 % interval or 30 % of the truth
    tp = true_parameters(seed, truth)
    for name in EXTENSION_PARAMETERS[truth]:
        p = d["extended"]["parameters"][name]
        true = getattr(tp, name)
        lo, hi = p["interval95"]
        assert (lo <= true <= hi) or abs(p["value"] - true) < 0.3 * abs(true), (name, p, true)


# default suite: a no-effect set and two effects (shorter runs keep it quick)
@pytest.mark.parametrize("seed", [6, 0, 4])
def test_hidden_effect_found_default(tmp_path, seed):
    d = _diagnose(tmp_path, seed, duration_s=8.0, report=(seed == 6))
    _check(d, seed)
    if seed == 6:
        md = (tmp_path / "report" / "report.md").read_text()
        assert "Cause: `none`" in md
        for png in ("evidence", "force_displacement", "force_velocity", "gas_pressure_volume", "residuals_vs_motion"):
            assert (tmp_path / "report" / f"{png}.png").stat().st_size > 1000


@pytest.mark.slow
@pytest.mark.parametrize("seed", list(range(14)))
def test_hidden_effect_found_every_effect(tmp_path, seed):
    _check(_diagnose(tmp_path, seed, duration_s=12.0), seed)

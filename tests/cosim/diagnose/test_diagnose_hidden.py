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


def _diagnose(tmp_path, seed, duration_s):
    data = tmp_path / "data"
    write_dataset(data, seed=seed, duration_s=duration_s)
    out = tmp_path / "diag.json"
    assert main(["diagnose", str(data), "--json", str(out), "--quiet"]) == 0
    return json.loads(out.read_text())


def _check(d, seed):
    truth = hidden_effect_for_seed(seed)
    assert d["cause"] == truth, (truth, [(c["name"], c["heldout_error"], c["criterion"], c["heldout_z"]) for c in d["candidates"]])
    assert {c["name"] for c in d["candidates"]} == set(HIDDEN_CHOICES) - {"none"}
    if truth == "none":
        # the calibrated baseline reaches the sensor noise (normalised error ~ 1)
        assert d["baseline"]["heldout_error"] < 1.1
        assert d["gain"] == 0.0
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
    _check(_diagnose(tmp_path, seed, duration_s=8.0), seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", list(range(14)))
def test_hidden_effect_found_every_effect(tmp_path, seed):
    _check(_diagnose(tmp_path, seed, duration_s=12.0), seed)

"""Per-case plots of a sweep are opt-in (`cosim sweep --case-plots`): the default runner asks
run_scenario for none, the plotting runner for them, and the CLI picks the runner by the flag."""
from __future__ import annotations

import pytest
import yaml

from cosim import cli
from fake_runners import base_scenario


def _recording_run_scenario(calls):
    class Summary:
        def as_dict(self):
            return {"status": "ok"}

    def fake(scenario, out_dir, **kw):
        calls.append(kw.get("plots", True))  # run_scenario's own default is True
        return Summary()

    return fake


@pytest.mark.parametrize("name, want", [("run_scenario_case", False), ("run_scenario_case_with_plots", True)])
def test_case_runner_asks_for_plots_only_when_told(monkeypatch, name, want):
    import cosim.run
    from cosim.sweep import runner

    calls: list[bool] = []
    monkeypatch.setattr(cosim.run, "run_scenario", _recording_run_scenario(calls))
    getattr(runner, name)(base_scenario(), "unused")
    assert calls == [want]


@pytest.mark.parametrize("flag, want", [([], "run_scenario_case"), (["--case-plots"], "run_scenario_case_with_plots")])
def test_cli_picks_the_runner_by_the_flag(tmp_path, monkeypatch, flag, want):
    import cosim.sweep.execute as execute

    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base_scenario()))
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"scenarios": {"t": "base.yaml"},
                                     "grid": {"units.hydraulics.parameters.pipe_diameter": [0.003]}}))
    used = []

    def fake_sweep(cases, out, *, runner, **kw):
        used.append(runner.__name__)
        return execute.SweepOutcome(out, [], [], 0.0)

    monkeypatch.setattr(execute, "run_sweep", fake_sweep)
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["cosim.commands.sweep"])
    assert cli.main(["sweep", str(sweep), "--out", str(tmp_path / "o"), "--no-progress", *flag]) == 0
    assert used == [want]


def test_case_plots_refused_with_a_custom_runner(tmp_path, monkeypatch, capsys):
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base_scenario()))
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"scenarios": {"t": "base.yaml"},
                                     "grid": {"units.hydraulics.parameters.pipe_diameter": [0.003]}}))
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["cosim.commands.sweep"])
    argv = ["sweep", str(sweep), "--out", str(tmp_path / "o"), "--runner", "fake_runners:echo_runner", "--case-plots"]
    assert cli.main(argv) == 2
    assert "--case-plots" in capsys.readouterr().err

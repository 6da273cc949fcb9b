"""Writing small study files (bases, paper sweeps, study) for the sensitivity tests."""
from __future__ import annotations

from pathlib import Path

import yaml

from sens_runners import base_scenario

__all__ = ["write_study", "run_cli"]

P = "units.hydraulics.parameters."


def write_study(root: Path, study: dict, *, barriers=("trapezoid",), sweeps: dict | None = None,
                fit_set: dict | None = None, base_extra: dict | None = None) -> Path:
    """Write bases (one per barrier), sweep files, a fit set and the study file; return its path.

    study: the study mapping without 'scenarios' (added: the bases, relative to it);
    sweeps: key -> grid values of the paper sweep (diameter, length, chamber, slack).
    """
    (root / "bases").mkdir(parents=True, exist_ok=True)
    for b in barriers:
        data = base_scenario(b)
        data.update(base_extra or {})
        (root / "bases" / f"{b}.yaml").write_text(yaml.safe_dump(data))
    paths = {"diameter": P + "pipe_diameter", "length": P + "pipe_length", "chamber": P + "gas_chamber_length",
             "slack": P + "gas_chamber_length"}
    paper = {}
    for key, grid in (sweeps or {}).items():
        f = root / "sweeps" / f"{key}.yaml"
        f.parent.mkdir(exist_ok=True)
        f.write_text(yaml.safe_dump({"scenarios": {b: f"../bases/{b}.yaml" for b in barriers},
                                     "grid": {paths[key]: grid}}))
        paper[key] = f"sweeps/{key}.yaml"
    if fit_set is not None:
        (root / "fit-set.yaml").write_text(yaml.safe_dump(fit_set))
    spec = {"scenarios": {b: f"bases/{b}.yaml" for b in barriers}, **study}
    if paper:
        spec.setdefault("outputs", {})["paper"] = paper
    path = root / "study.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def run_cli(monkeypatch, argv: list[str]) -> int:
    """cosim's dispatcher with only the sensitivity command registered."""
    from cosim import cli

    monkeypatch.setattr(cli, "COMMAND_MODULES", ["cosim.commands.sensitivity"])
    return cli.main(argv)

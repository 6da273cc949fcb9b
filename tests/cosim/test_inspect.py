"""`cosim fmu inspect` on FMUs of two origins: the plain-C vendor strut (tests/vendor) and our
pythonfmu hydropneumatic FMU. The references are what each FMU's sources state: the
hand-written modelDescription.xml / vendor_strut.c (units mm, bar, kN; extension positive;
no state; fixed 1 ms step) and docs/architecture.md's port names for ours."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vendor"))
from vendor_fmus import VENDOR_MAPPING, build_vendor_strut, isolated_build, model_exchange_only  # noqa: E402

from cosim.cli import main  # noqa: E402
from cosim.errors import FMUError  # noqa: E402
from cosim.fmi.inspect import inspect_fmu, render_report  # noqa: E402


@pytest.fixture(scope="module")
def vendor_fmu(tmp_path_factory) -> Path:
    return build_vendor_strut(tmp_path_factory.mktemp("vendor_inspect"))


def yaml_block(text: str) -> dict:
    return yaml.safe_load(text[text.index("\nunits:") + 1:])


def test_capabilities_and_units_of_the_vendor_fmu(vendor_fmu):
    """What the hand-written description declares: FMI 2.0, no rollback, fixed 1 ms, mm/bar/kN units."""
    rep = inspect_fmu(vendor_fmu)
    assert (rep.fmi_version, rep.can_rollback, rep.variable_step, rep.fixed_step_s) == ("2.0", False, False, 0.001)
    units = {name: unit for rows in rep.variables.values() for name, _, unit, _ in rows}
    assert units["strut_4.stroke"] == "mm" and units["strut_4.pressure"] == "bar" and units["tensioner.force"] == "kN"
    assert len(rep.variables["input"]) == 14 and len(rep.variables["output"]) == 13 and len(rep.variables["parameter"]) == 8


def test_suggested_mapping_is_the_hand_written_one(vendor_fmu):
    """The YAML block's mapping for the chassis ports equals the mapping written by hand from the
    vendor's documentation (names, index pattern, sign -1 for its extension-positive convention)."""
    block = yaml_block(render_report(inspect_fmu(vendor_fmu)))
    got = block["units"]["hydraulics"]["mapping"]
    assert got == VENDOR_MAPPING  # incl. the gauge pressure's offset, read from "gauge" in its description
    assert Path(block["units"]["hydraulics"]["path"]) == vendor_fmu


def test_pasted_block_makes_a_valid_swapped_scenario(vendor_fmu):
    """The block pasted into a scenario (plus master and road) passes the schema and the reference
    checks against the FMU (mapping resolved, outputs and default connections found)."""
    from cosim.run import build_units
    from cosim.scenario import scenario_from_dict

    data = yaml_block(render_report(inspect_fmu(vendor_fmu)))
    data.update({"master": {"macro_step_s": 0.001, "end_time_s": 0.01}, "road": {"type": "flat"}})
    units = build_units(scenario_from_dict(data))
    assert units["hydraulics"].variables()["cylinder[6].force"].unit == "N"
    units["chassis"].terminate()


def test_our_fmu_maps_onto_itself(hydro_fmu):
    """Our own FMU: every chassis port maps to the variable of the same name, sign +1, SI."""
    rep = inspect_fmu(hydro_fmu)
    assert rep.can_rollback and rep.variable_step and rep.fixed_step_s is None
    got = yaml_block(render_report(rep))["units"]["hydraulics"]["mapping"]
    assert got["cylinder[1..6].force"] == {"variable": "cylinder[{i}].force"}
    assert got["tension.velocity"] == {"variable": "tension.velocity"}
    assert got["cylinder[1..6].p_gas"] == {"variable": "cylinder[{i}].p_gas"}  # "absolute", as ours
    assert got["cylinder[1..6].oil_flow"] == {"variable": "cylinder[{i}].oil_flow"}  # "into the chamber"
    assert got["cylinder[1..6].end_stop"] == {"variable": "cylinder[{i}].end_stop"}
    assert set(got) == {"cylinder[1..6].displacement", "cylinder[1..6].velocity", "cylinder[1..6].force",
                        "tension.displacement", "tension.velocity", "tension.force", "cylinder[1..6].p_gas",
                        "cylinder[1..6].oil_flow", "cylinder[1..6].end_stop"}


@pytest.fixture(scope="module")
def hydro_fmu() -> Path:
    return isolated_build("hydro")


def test_cli_prints_report_and_exits_0(vendor_fmu, capsys):
    assert main(["fmu", "inspect", str(vendor_fmu)]) == 0
    out = capsys.readouterr().out
    assert "state rollback (get/set FMU state): no" in out and "fixed step: 0.001 s" in out
    assert yaml_block(out)["units"]["hydraulics"]["type"] == "fmu"


def test_bad_inputs_exit_2_with_a_clear_message(vendor_fmu, tmp_path, capsys):
    """Missing file, not a zip, a zip without modelDescription.xml, model exchange only."""
    notzip = tmp_path / "x.fmu"
    notzip.write_text("hello")
    import zipfile

    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("readme.txt", "no description")
    me = model_exchange_only(vendor_fmu, tmp_path / "me.fmu")
    cases = [(tmp_path / "missing.fmu", "file not found"), (notzip, "not a zip archive"),
             (empty, "no modelDescription.xml"), (me, "not a co-simulation FMU (it offers only model exchange)")]
    for path, words in cases:
        with pytest.raises(FMUError, match=words.replace("(", r"\(").replace(")", r"\)")):
            inspect_fmu(path)
        assert main(["fmu", "inspect", str(path)]) == 2
        err = capsys.readouterr().err
        assert str(path) in err and words in err

"""Build the chassis FMU (FMI 2.0 co-simulation, pythonfmu) for one chassis configuration.

``build_chassis_fmu(out_dir, params=..., road=..., track=...)`` writes
out_dir/chassis.fmu: the slave fmus/chassis_fmu/chassis_slave.py (staged under a
content-hashed module name, FMUs in one process share sys.modules) and
``chassis_config.json`` (parameters incl. speed, road, track, and the variables of
chassis.TrackedChassis with the chassis' initial input values as start values). The model
description is completed with units, UnitDefinitions and a ModelStructure listing every
output. Signs and units: the chassis API's (docs/architecture.md), SI.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any
from xml.dom import minidom
from xml.etree import ElementTree as ET

from fmus.build import UNIT_EXPONENTS, FMUBuildError, rewrite_model_description, run_fmu_builder

__all__ = ["build_chassis_fmu", "build_chassis_fmu_isolated", "CHASSIS_FMU_NAME", "chassis_config"]

CHASSIS_FMU_NAME = "chassis"
_SLAVE = Path(__file__).resolve().parent / "chassis_slave.py"


def chassis_config(*, params: Any, road: Any, track: str) -> dict[str, Any]:
    """The JSON the slave builds its TrackedChassis from (and its variables, read from one)."""
    from chassis import TrackedChassis

    ch = TrackedChassis(params=params, road=road, track=track)
    try:
        variables = [{"name": v.name, "causality": v.causality, "unit": v.unit, "description": v.description,
                      "start": float(ch.get_value(v.name)) if v.causality == "input" else None}
                     for v in ch.variables()]
    finally:
        ch.close()
    return {"model_identifier": CHASSIS_FMU_NAME, "params": params.model_dump(mode="json"),
            "road": road.model_dump(mode="json"), "track": track, "variables": variables}


def build_chassis_fmu(out_dir: str | Path, *, params: Any, road: Any, track: str = "band") -> Path:
    """Build out_dir/chassis.fmu for chassis.ChassisParameters params, chassis.Road road and track."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / f"{CHASSIS_FMU_NAME}.fmu"
    config = chassis_config(params=params, road=road, track=track)
    h = hashlib.sha256(_SLAVE.read_bytes())
    h.update(json.dumps(config, sort_keys=True).encode())
    digest = h.hexdigest()[:12]
    with tempfile.TemporaryDirectory(prefix="chassis_fmu_build_") as tmp:
        stage = Path(tmp)
        script = stage / f"chassis_slave_{digest}.py"
        shutil.copy2(_SLAVE, script)
        (stage / "chassis_config.json").write_text(json.dumps(config, indent=1))
        built = run_fmu_builder(script, stage / "out", files=(stage / "chassis_config.json",),
                                options={"canGetAndSetFMUstate": True, "canSerializeFMUstate": False,
                                         "canHandleVariableCommunicationStepSize": True,
                                         "needsExecutionTool": False}, final=dest)
        _complete(built, dest, config)
    with zipfile.ZipFile(dest) as z:
        if f"binaries/linux64/{CHASSIS_FMU_NAME}.so" not in z.namelist():
            raise FMUBuildError(f"{dest}: built without binaries/linux64/{CHASSIS_FMU_NAME}.so", path=str(dest))
    return dest


def build_chassis_fmu_isolated(out_dir: str | Path, *, params: Any, road: Any, track: str = "band") -> Path:
    """build_chassis_fmu in a child process (same arguments, same result).

    Keeps the PyBullet client that reads the variables out of the caller too; cosim
    export-ssp and the tests use it.
    """
    import subprocess

    args = json.dumps({"out": str(out_dir), "params": params.model_dump(mode="json"),
                       "road": road.model_dump(mode="json"), "track": track})
    code = ("import json, sys\n"
            "from chassis import ChassisParameters, Road\n"
            "from fmus.chassis_fmu.build import build_chassis_fmu\n"
            "a = json.loads(sys.stdin.read())\n"
            "road = dict(a['road'])\n"
            "if road.get('points') is not None: road['points'] = tuple(tuple(p) for p in road['points'])\n"
            "p = build_chassis_fmu(a['out'], params=ChassisParameters(**a['params']), road=Road(**road), track=a['track'])\n"
            "print('BUILT', p)\n")
    proc = subprocess.run([sys.executable, "-c", code], input=args, capture_output=True, text=True)
    built = [ln[6:] for ln in proc.stdout.splitlines() if ln.startswith("BUILT ")]
    if proc.returncode != 0 or not built:
        raise FMUBuildError(f"building the chassis FMU in {out_dir} failed: {proc.stderr.strip()[-1500:]}",
                       path=str(out_dir))
    return Path(built[-1])


def _complete(src: Path, dest: Path, config: dict[str, Any]) -> None:
    """Copy the FMU with units, UnitDefinitions and a full ModelStructure in its description."""
    rewrite_model_description(src, dest, lambda xml: _completed_description(xml, config))


def _completed_description(xml: bytes, config: dict[str, Any]) -> bytes:
    units = {v["name"]: v["unit"] for v in config["variables"]}
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables")
    outputs = []
    for i, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        real = sv.find("Real")
        if real is not None and sv.get("name") in units:
            real.set("unit", units[sv.get("name")])
        if sv.get("causality") == "output":
            outputs.append(i)
    defs = ET.Element("UnitDefinitions")
    for u in sorted(set(units.values())):
        ET.SubElement(ET.SubElement(defs, "Unit", name=u), "BaseUnit",
                      {n: str(e) for n, e in UNIT_EXPONENTS[u].items()})
    root.insert(list(root).index(root.find("CoSimulation")) + 1, defs)
    old = root.find("ModelStructure")
    if old is not None:
        root.remove(old)
    ms = ET.SubElement(root, "ModelStructure")
    out_el = ET.SubElement(ms, "Outputs")
    init_el = ET.SubElement(ms, "InitialUnknowns")
    for i in outputs:
        # positions, velocities and accelerations follow from the state: no direct feedthrough
        ET.SubElement(out_el, "Unknown", index=str(i), dependencies="")
        ET.SubElement(init_el, "Unknown", index=str(i))
    return minidom.parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")

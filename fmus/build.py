"""Build ``hydropneumatic.fmu`` (FMI 2.0 co-simulation) from the Python physics.

pythonfmu packs the slave and a copy of itself; this module stages the slave with the
physics package under a content-hashed name (two builds can share a process), writes the
manifest (parameter defaults, units, bounds from ``fmus.params``), declares the runtime
requirements (numpy, numba) and rewrites the model description so that it declares units
and a complete ModelStructure (pythonfmu's own fails ``fmpy validate``).
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from fmus.params import parameter_table
from fmus.physics.interface import INPUTS, OUTPUTS

__all__ = ["FMUBuildError", "build_fmu", "run_fmu_builder", "stage_physics", "rewrite_model_description", "FMU_NAME", "UNIT_EXPONENTS", "source_digest"]

FMU_NAME = "hydropneumatic"


class FMUBuildError(RuntimeError):
    """Building an FMU failed: message (with the builder's last lines) and path.

    The builders raise only this (fmus imports nothing of cosim); cosim turns it into
    its own errors where it calls a builder.
    """

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path

_HERE = Path(__file__).resolve().parent
_PHYSICS = _HERE / "physics"
_SLAVE = _HERE / "slave" / "hydropneumatic_slave.py"
_LOADER = _HERE / "slave" / "physics_loader.py"
_EXIT = _HERE / "pythonfmu_exit.py"  # bundled as pythonfmu_exit.py: the slaves' exit fix
_RUNTIME_REQUIREMENTS = "numpy\nnumba\n"

# SI base-unit exponents of every unit the FMU declares (FMI 2.0 UnitDefinitions)
UNIT_EXPONENTS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "s": {"s": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "m3": {"m": 3},
    "m3/s": {"m": 3, "s": -1},
    "kg/m3": {"kg": 1, "m": -3},
    "Pa.s": {"kg": 1, "m": -1, "s": -1},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "m3/(s.Pa)": {"kg": -1, "m": 4, "s": 1},
    # the chassis FMU's (fmus.chassis_fmu)
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
}


def _physics_files() -> list[Path]:
    return sorted(p for p in _PHYSICS.glob("*.py"))


def stage_physics(stage: Path, pkg: str) -> tuple[list[Path], str]:
    """Copy the physics package (as pkg), its loader and pythonfmu_exit.py into a build's
    staging folder.

    Returns (project files to bundle, the loader's module name for the manifest).
    """
    (stage / pkg).mkdir()
    for f in _physics_files():
        shutil.copy2(f, stage / pkg / f.name)
    loader = f"{pkg}_loader"
    shutil.copy2(_LOADER, stage / f"{loader}.py")
    shutil.copy2(_EXIT, stage / _EXIT.name)
    return [stage / pkg, stage / f"{loader}.py", stage / _EXIT.name], loader


def source_digest() -> str:
    """Hash of everything that defines the FMU's behaviour (physics, slave, parameters)."""
    h = hashlib.sha256()
    for f in [*_physics_files(), _SLAVE, _LOADER, _EXIT]:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    h.update(json.dumps(parameter_table(), sort_keys=True).encode())
    return h.hexdigest()


def build_fmu(out_dir: str | Path, *, force: bool = True) -> Path:
    """Build the FMU into out_dir/hydropneumatic.fmu and return its path.

    out_dir: build folder (created). force: rebuild even if an FMU built from the same
    sources is already there (its digest is recorded next to it).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / f"{FMU_NAME}.fmu"
    digest = source_digest()
    stamp = out_dir / f"{FMU_NAME}.fmu.sha256"
    if not force and dest.exists() and stamp.exists() and stamp.read_text().strip() == digest:
        return dest
    pkg = f"hpphys_{digest[:12]}"
    with tempfile.TemporaryDirectory(prefix="hpfmu_build_") as tmp:
        stage = Path(tmp)
        script = stage / f"hydropneumatic_slave_{digest[:12]}.py"
        shutil.copy2(_SLAVE, script)
        files, loader = stage_physics(stage, pkg)
        manifest = {"physics_package": pkg, "loader_module": loader, "digest": digest,
                    "parameters": parameter_table()}
        (stage / "manifest.json").write_text(json.dumps(manifest, indent=1))
        (stage / "requirements.txt").write_text(_RUNTIME_REQUIREMENTS)
        tmp_fmu = stage / "out" / f"{FMU_NAME}.fmu"
        run_fmu_builder(script, tmp_fmu, files=(*files, stage / "manifest.json", stage / "requirements.txt"),
                        options={"canGetAndSetFMUstate": True, "canSerializeFMUstate": True,
                                 "canHandleVariableCommunicationStepSize": True,
                                 "needsExecutionTool": False}, final=dest)
        rewrite_model_description(tmp_fmu, dest, _complete_model_description)
    with zipfile.ZipFile(dest) as z:
        if f"binaries/linux64/{FMU_NAME}.so" not in z.namelist():
            raise FMUBuildError(f"{dest}: built without binaries/linux64/{FMU_NAME}.so "
                           "(pythonfmu installed without its binaries?)", path=str(dest))
    stamp.write_text(digest + "\n")
    return dest


_BUILD_CHILD = """
import json, sys
from importlib import import_module
a = json.loads(sys.argv[1])
builder = import_module(a["package"]).FmuBuilder
print("BUILT", builder.build_FMU(a["script"], dest=a["dest"], project_files=a["files"], **a["options"]))
"""


def run_fmu_builder(script: str | Path, dest: str | Path, *, files: tuple = (), options: dict | None = None,
                    package: str = "pythonfmu", final: str | Path | None = None) -> Path:
    """Build an FMU with pythonfmu (or pythonfmu3) in a child process; returns its path.

    script: the slave module; dest: FMU file or folder; files: project files; options:
    the builder's model options; package: "pythonfmu" or "pythonfmu3"; final: the path
    to name in errors (default dest).
    In-process building is unsafe once any pythonfmu FMU has been loaded: the FMU puts its
    own copy of pythonfmu (without the binaries) first on sys.path, so a builder imported
    afterwards zips an FMU with no binaries; and the builder imports the slave, which then
    shadows a loaded FMU's own slave module (seen: segfault in fmi2Instantiate).
    """
    script = Path(script)
    args = {"script": str(script), "dest": str(dest), "files": [str(f) for f in files],
            "options": dict(options or {}), "package": package}
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", _BUILD_CHILD, json.dumps(args)], capture_output=True,
                          text=True, env=env, cwd=str(script.parent), timeout=600)
    built = [ln[6:] for ln in proc.stdout.splitlines() if ln.startswith("BUILT ")]
    if proc.returncode != 0 or not built or not Path(built[-1]).exists():
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        raise FMUBuildError(f"building {final or dest} failed: " + " | ".join(tail), path=str(final or dest))
    return Path(built[-1])


def rewrite_model_description(src: Path, dest: Path, transform) -> None:
    """Copy the FMU src to dest with transform(modelDescription.xml bytes) -> bytes applied
    (and without compiled .pyc files); written to a part file, then moved into place."""
    with zipfile.ZipFile(src) as zin:
        fixed = transform(zin.read("modelDescription.xml"))
        tmp = dest.with_suffix(".fmu.part")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                if item.filename == "modelDescription.xml":
                    zout.writestr("modelDescription.xml", fixed)
                elif not item.filename.endswith(".pyc"):
                    zout.writestr(item, zin.read(item.filename))
    tmp.replace(dest)


def _complete_model_description(xml: bytes) -> bytes:
    root = ET.fromstring(xml)
    units: dict[str, str] = {p["name"]: p["unit"] for p in parameter_table() if p["unit"]}
    units.update({p.name: p.unit for p in (*INPUTS, *OUTPUTS) if p.unit})
    units["gas_precharge_volume"] = "m3"

    variables = root.find("ModelVariables")
    index_of: dict[str, int] = {}
    outputs, calculated = [], []
    for i, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        index_of[name] = i
        real = sv.find("Real")
        if real is not None and name in units:
            real.set("unit", units[name])
        if sv.get("causality") == "output":
            outputs.append(name)
        elif sv.get("causality") == "calculatedParameter":
            calculated.append(name)

    used = sorted(set(units.values()))
    defs = ET.Element("UnitDefinitions")
    for u in used:
        unit = ET.SubElement(defs, "Unit", name=u)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNIT_EXPONENTS[u].items()})
    cosim_pos = list(root).index(root.find("CoSimulation"))
    root.insert(cosim_pos + 1, defs)

    exp = root.find("DefaultExperiment")
    if exp is None:
        exp = ET.Element("DefaultExperiment")
        root.insert(list(root).index(variables), exp)
    exp.set("startTime", "0.0")
    exp.set("stepSize", "0.001")

    deps = {p.name: p.depends for p in OUTPUTS}
    old = root.find("ModelStructure")
    root.remove(old)
    ms = ET.SubElement(root, "ModelStructure")
    out_el = ET.SubElement(ms, "Outputs")
    for name in outputs:
        d = " ".join(str(index_of[n]) for n in deps.get(name, ()))
        ET.SubElement(out_el, "Unknown", index=str(index_of[name]), dependencies=d,
                      dependenciesKind=" ".join("dependent" for _ in deps.get(name, ())))
    init_el = ET.SubElement(ms, "InitialUnknowns")
    for name in sorted(outputs + calculated, key=lambda n: index_of[n]):
        ET.SubElement(init_el, "Unknown", index=str(index_of[name]))
    pretty = minidom.parseString(ET.tostring(root, encoding="UTF-8"))
    return pretty.toprettyxml(indent="  ", encoding="UTF-8")

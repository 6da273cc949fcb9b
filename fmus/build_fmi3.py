"""Build ``hydropneumatic_fmi3.fmu`` (FMI 3.0 co-simulation, pythonfmu3) from the Python physics.

The FMI 3.0 twin of :mod:`fmus.build`: the same physics package staged under a
content-hashed name, the same parameter manifest (``fmus.params``), plus the SI
exponents of every unit (FMI 3.0 UnitDefinitions, from ``fmus.build.UNIT_EXPONENTS``),
slave fmus/slave3/hydropneumatic3_slave.py. Variables, signs and units equal the FMI 2.0
FMU's (docs/architecture.md), plus the independent variable ``time`` (s).
"""
from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
import zipfile
from pathlib import Path

from fmus.build import FMUBuildError, _EXIT, _LOADER, UNIT_EXPONENTS, _physics_files, run_fmu_builder, source_digest, stage_physics
from fmus.params import parameter_table
from fmus.physics.interface import INPUTS, OUTPUTS

__all__ = ["build_fmu3", "FMU3_NAME", "source_digest3"]

FMU3_NAME = "hydropneumatic_fmi3"
_SLAVE3 = Path(__file__).resolve().parent / "slave3" / "hydropneumatic3_slave.py"
_RUNTIME_REQUIREMENTS = "numpy\nnumba\n"


def source_digest3() -> str:
    """Hash of everything that defines the FMI 3.0 FMU (physics, slave, parameters)."""
    h = hashlib.sha256()
    for f in [*_physics_files(), _LOADER, _EXIT, _SLAVE3]:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    h.update(json.dumps(parameter_table(), sort_keys=True).encode())
    return h.hexdigest()


def _unit_exponents() -> dict[str, dict[str, int]]:
    used = {p["unit"] for p in parameter_table() if p["unit"]} | {p.unit for p in (*INPUTS, *OUTPUTS) if p.unit} | {"s"}
    return {u: UNIT_EXPONENTS[u] for u in sorted(used)}


def build_fmu3(out_dir: str | Path, *, force: bool = True) -> Path:
    """Build the FMI 3.0 FMU into out_dir/hydropneumatic_fmi3.fmu and return its path.

    out_dir: build folder (created); force: rebuild even if one built from the same
    sources is there (digest recorded next to it).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / f"{FMU3_NAME}.fmu"
    digest = source_digest3()
    stamp = out_dir / f"{FMU3_NAME}.fmu.sha256"
    if not force and dest.exists() and stamp.exists() and stamp.read_text().strip() == digest:
        return dest
    # the FMI 2.0 FMU's physics package name (its digest covers the physics sources): both
    # FMUs then share one per-user copy and one numba cache instead of compiling twice
    pkg = f"hpphys_{source_digest()[:12]}"
    with tempfile.TemporaryDirectory(prefix="hpfmu3_build_") as tmp:
        stage = Path(tmp)
        # a unique module name: FMUs in one process share sys.modules (fmi-notes)
        script = stage / f"hydropneumatic3_slave_{digest[:12]}.py"
        shutil.copy2(_SLAVE3, script)
        files, loader = stage_physics(stage, pkg)
        manifest = {"physics_package": pkg, "loader_module": loader, "digest": digest,
                    "parameters": parameter_table(),
                    "unit_exponents": _unit_exponents(), "model_identifier": FMU3_NAME}
        (stage / "manifest.json").write_text(json.dumps(manifest, indent=1))
        (stage / "requirements.txt").write_text(_RUNTIME_REQUIREMENTS)
        out = stage / "out"
        built = run_fmu_builder(script, out, files=(*files, stage / "manifest.json", stage / "requirements.txt"),
                                options={"canGetAndSetFMUState": True, "canSerializeFMUState": True,
                                         "canHandleVariableCommunicationStepSize": True,
                                         "needsExecutionTool": False},
                                package="pythonfmu3", final=dest)
        shutil.copy2(built, dest)
    with zipfile.ZipFile(dest) as z:
        if f"binaries/x86_64-linux/{FMU3_NAME}.so" not in z.namelist():  # FMI 3.0 platform tuple
            raise FMUBuildError(f"{dest}: built without binaries/x86_64-linux/{FMU3_NAME}.so "
                           "(pythonfmu3 installed without its binaries?)", path=str(dest))
    stamp.write_text(digest + "\n")
    return dest

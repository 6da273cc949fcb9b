"""Example vendor FMUs written in C, built here with gcc against the FMI 2.0 headers fmpy ships.

``one-strut`` (one_strut.c, one_strut.xml): a hydraulic tool's export of one strut, in the
vendor's own units (rod displacement mm and velocity mm/s, extension positive; rod force
kN, positive resisting compression; pressures bar absolute; oil flow L/min), one instance
per cylinder in scenarios/per-cylinder.yaml. ``build_example(name, out_dir)`` compiles and
zips it into out_dir/<ident>.fmu (``cosim fmu build --example one-strut``). Why by hand:
no library builds an FMU from plain C sources; this is fmpy's own header set plus gcc.
"""
from __future__ import annotations

import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from fmus.build import FMUBuildError

__all__ = ["EXAMPLES", "build_c_fmu", "build_example", "example_for_file"]

HERE = Path(__file__).resolve().parent

# name -> (model identifier, C source, model description), files in this folder
EXAMPLES: dict[str, tuple[str, str, str]] = {
    "one-strut": ("one_strut", "one_strut.c", "one_strut.xml"),
}


def build_c_fmu(out_dir: Path, ident: str, source: Path, description: Path) -> Path:
    """Compile source (C) against fmpy's FMI 2.0 headers and zip it with description into
    out_dir/<ident>.fmu (linux64 binary); raises FMUBuildError with gcc's message."""
    import fmpy

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if shutil.which("gcc") is None:
        raise FMUBuildError(f"building {ident}.fmu needs gcc (a C compiler) on PATH; install it (e.g. apt-get install gcc)")
    headers = Path(fmpy.__file__).parent / "c-code"
    with tempfile.TemporaryDirectory() as d:
        so = Path(d) / f"{ident}.so"
        res = subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wno-unused-parameter", f"-I{headers}",
                              "-o", str(so), str(source), "-lm"], capture_output=True, text=True)
        if res.returncode != 0:
            raise FMUBuildError(f"gcc failed on {source}:\n{res.stderr[-2000:]}")
        fmu = out_dir / f"{ident}.fmu"
        tmp = out_dir / f".{ident}.fmu.part"
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(description, "modelDescription.xml")
            z.write(so, f"binaries/linux64/{ident}.so")
        tmp.replace(fmu)  # a complete archive or none: an interrupted build leaves no broken FMU
    return fmu


def build_example(name: str, out_dir: Path) -> Path:
    """Build the example FMU ``name`` (a key of EXAMPLES) into out_dir; returns its path."""
    if name not in EXAMPLES:
        raise FMUBuildError(f"unknown example FMU {name!r}; valid: {', '.join(EXAMPLES)}")
    ident, src, xml = EXAMPLES[name]
    return build_c_fmu(out_dir, ident, HERE / src, HERE / xml)


def example_for_file(path: Path) -> str | None:
    """The example whose built file name is path's (e.g. 'one-strut' for .../one_strut.fmu), or None."""
    for name, (ident, _src, _xml) in EXAMPLES.items():
        if Path(path).name == f"{ident}.fmu":
            return name
    return None

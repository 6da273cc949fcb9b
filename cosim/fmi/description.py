"""The one place an FMU file is checked: archive, model description, binary, capabilities.

:func:`fmu_problem` says why a file is not a usable FMI 2.0/3.0 co-simulation FMU for
this platform (None if it is), without loading its library: the file exists and is a zip
archive; no entry is an absolute path or climbs out of the archive (``..``);
``modelDescription.xml`` is there and is an FMI model description (root
``fmiModelDescription`` with an ``fmiVersion`` of 2.0 or 3.x: fmpy itself fails on other
XML with an AttributeError); it offers co-simulation; the binary of this platform
(``binaries/linux64/<modelIdentifier>.so`` for FMI 2.0, ``binaries/x86_64-linux/...`` for
3.0, as fmpy looks them up) is in the archive. :func:`read_description` returns the
parsed description (fmpy's) or raises :class:`cosim.errors.FMUError` with that reason.

:func:`variable_infos` turns the description's variables into
:class:`cosim.units.base.VariableInfo` (types Real/Integer/Boolean; FMI 3.0 Float64,
Int32 ... are folded into those; String, Binary and Clock are left out) plus the value
reference of each, and :func:`fixed_step_s` reads the one step a fixed-step FMU accepts.
Values and units are the FMU's own.
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path, PurePosixPath
from typing import Any
from xml.etree import ElementTree as ET

from cosim.errors import FMUError
from cosim.units.base import VariableInfo

__all__ = [
    "TYPE_NAMES",
    "fmu_problem",
    "read_description",
    "variable_infos",
    "read_fmu_variables",
    "fixed_step_s",
    "unit_of",
    "binary_path",
]

# FMI type names -> the three this master exchanges
TYPE_NAMES = {
    "Real": "Real",
    "Float64": "Real",
    "Float32": "Real",
    "Integer": "Integer",
    "Int32": "Integer",
    "Int64": "Integer",
    "Boolean": "Boolean",
}
_MAX_DESCRIPTION_BYTES = 64 * 1024 * 1024  # a real description is kB to a few MB


def binary_path(fmi_version: str, model_identifier: str) -> str:
    """The archive entry of the shared library fmpy loads on this platform."""
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    folder = platform_tuple if fmi_version.startswith("3") else platform
    return f"binaries/{folder}/{model_identifier}{sharedLibraryExtension}"


def _root_of(z: zipfile.ZipFile) -> tuple[str | None, str | None]:
    """(root tag, fmiVersion) of modelDescription.xml, reading only its first element."""
    info = z.getinfo("modelDescription.xml")
    if info.file_size > _MAX_DESCRIPTION_BYTES:
        raise ValueError(f"modelDescription.xml is {info.file_size} bytes (limit {_MAX_DESCRIPTION_BYTES})")
    with z.open(info) as f:
        for _, elem in ET.iterparse(f, events=("start",)):
            tag = elem.tag.rpartition("}")[2]
            return tag, elem.get("fmiVersion")
    return None, None


def fmu_problem(path: str | os.PathLike, *, need_binary: bool = True) -> str | None:
    """Why ``path`` is not a usable co-simulation FMU (None if it is); see the module docstring.

    need_binary: also require this platform's shared library in the archive.
    """
    path = Path(path)
    if not path.exists():
        from fmus.examples import example_for_file

        example = example_for_file(path)
        if example is not None:
            return (f"FMU file not found: {path} (the example vendor FMU of the shipped scenarios, built from C: "
                    f"`cosim fmu build --example {example} --out {path.parent}`)")
        return f"FMU file not found: {path}"
    if path.is_dir():
        return f"{path} is a folder; give the .fmu file"
    if not zipfile.is_zipfile(path):
        return f"{path} is not an FMU (not a zip archive)"
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            for n in names:
                pure = PurePosixPath(n.replace("\\", "/"))
                if pure.is_absolute() or ".." in pure.parts or (len(n) > 1 and n[1] == ":"):
                    return f"{path}: archive entry {n!r} is an absolute path or leaves the archive; refused"
            if "modelDescription.xml" not in names:
                return f"{path} is not an FMU (no modelDescription.xml inside)"
            try:
                tag, version = _root_of(z)
            except (ET.ParseError, ValueError) as exc:
                return f"{path}: modelDescription.xml is not readable XML ({exc})"
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        return f"{path}: cannot read the archive ({exc})"
    if tag != "fmiModelDescription" or not version:
        return (f"{path}: modelDescription.xml is not an FMI model description (root element <{tag}>"
                f"{'' if version else ', no fmiVersion attribute'}); an FMU's description starts with "
                "<fmiModelDescription fmiVersion=\"2.0\" ...>")
    if version.startswith("1"):
        return f"{path} is an FMI {version} FMU; FMI 2.0 or 3.0 co-simulation is required"
    if version != "2.0" and not version.startswith("3."):
        return f"{path}: FMI version {version!r} is not supported (2.0 or 3.0)"
    try:
        md = _fmpy_description(path)
    except Exception as exc:  # noqa: BLE001 - any parse failure is the file's fault
        return f"{path}: cannot read modelDescription.xml ({type(exc).__name__}: {exc})"
    if md.coSimulation is None:
        kinds = [k for k, v in (("model exchange", md.modelExchange),
                                ("scheduled execution", getattr(md, "scheduledExecution", None))) if v is not None]
        return (f"{path} is not a co-simulation FMU (it offers only {', '.join(kinds) or 'no interface'}); "
                "the master needs an FMI 2.0/3.0 co-simulation FMU")
    if need_binary:
        want = binary_path(md.fmiVersion, md.coSimulation.modelIdentifier)
        if want not in names:
            have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
            return (f"{path}: no binary for this platform ({want} is missing; binaries for: "
                    f"{', '.join(have) or 'none'}); the FMU must be exported for {want.split('/')[1]}")
    return None


# (realpath, mtime_ns, size, need_binary) -> parsed model description, read-only for every
# user: a run reads it for the scenario check, the mapping and the unit (10-30 ms a parse)
_DESCRIPTIONS: dict[tuple[str, int, int, bool], Any] = {}


# (realpath, mtime_ns, size) -> fmpy's parse: fmu_problem and read_description with and
# without the binary check all read the same file (four parses of it per run before)
_PARSED: dict[tuple[str, int, int], Any] = {}


def _fmpy_description(path: Path):
    from fmpy import read_model_description

    try:
        st = os.stat(path)
        key = (os.path.realpath(path), st.st_mtime_ns, st.st_size)
    except OSError:
        key = None
    md = _PARSED.get(key) if key is not None else None
    if md is None:
        md = read_model_description(str(path), validate=False)
        if key is not None:
            _PARSED[key] = md
    return md


def read_description(path: str | os.PathLike, *, need_binary: bool = True):
    """fmpy's model description of a usable co-simulation FMU (parsed once per file
    version per process); FMUError saying what is wrong."""
    p = Path(path)
    try:
        st = p.stat()
        key = (os.path.realpath(p), st.st_mtime_ns, st.st_size, need_binary)
    except OSError:
        key = None
    md = _DESCRIPTIONS.get(key) if key is not None else None
    if md is not None:
        return md
    why = fmu_problem(path, need_binary=need_binary)
    if why:
        raise FMUError(why, path=str(path))
    md = _fmpy_description(p)
    if key is not None:
        _DESCRIPTIONS[key] = md
    return md


def unit_of(v: Any) -> str | None:
    """A variable's unit: its own or its declared type's."""
    u = v.unit
    if u is None and v.declaredType is not None:
        u = getattr(v.declaredType, "unit", None)
    return u


def variable_infos(md: Any) -> tuple[dict[str, VariableInfo], dict[str, tuple[str, int]]]:
    """(name -> VariableInfo, name -> (type, value reference)) of a model description."""
    infos: dict[str, VariableInfo] = {}
    refs: dict[str, tuple[str, int]] = {}
    for v in md.modelVariables:
        typ = TYPE_NAMES.get(v.type)
        if typ is None:
            continue  # String, Binary, Clock: not exchanged by this master
        start: Any = v.start
        if start is not None:
            try:
                start = {"Real": float, "Integer": int}.get(typ, lambda s: str(s).lower() in ("true", "1"))(start)
            except (TypeError, ValueError):
                start = None
        infos[v.name] = VariableInfo(v.name, v.causality or "local", typ, unit_of(v), v.description or "", start)
        refs[v.name] = (typ, v.valueReference)
    return infos, refs


def read_fmu_variables(path: str | os.PathLike) -> dict[str, VariableInfo]:
    """The variables of an FMU file, by name, without loading its library."""
    return variable_infos(read_description(path, need_binary=False))[0]


def fixed_step_s(md: Any) -> float | None:
    """The one communication step a co-simulation FMU accepts, or None if it takes any.

    FMI 3.0 declares ``fixedInternalStepSize``; an FMI 2.0 FMU that cannot handle a
    variable communication step size is held to its DefaultExperiment stepSize (what
    fixed-step exports such as Amesim's declare), when it gives one.
    """
    cs = md.coSimulation
    if cs is None:
        return None
    fixed = getattr(cs, "fixedInternalStepSize", None)
    if fixed:
        return float(fixed)
    if not cs.canHandleVariableCommunicationStepSize and md.defaultExperiment is not None \
            and md.defaultExperiment.stepSize:
        return float(md.defaultExperiment.stepSize)
    return None

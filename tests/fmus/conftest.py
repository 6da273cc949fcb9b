"""Build the hydropneumatic FMU once per test session into a temp dir."""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def hydro_fmu(tmp_path_factory) -> Path:
    """Path of a freshly built hydropneumatic.fmu."""
    from fmus.build import build_fmu

    return build_fmu(tmp_path_factory.mktemp("fmu"))


@pytest.fixture(scope="session")
def hydro_fmu_dir(hydro_fmu, tmp_path_factory) -> Path:
    """The FMU extracted once; instances share its library (never unloaded: see fmi-notes)."""
    d = tmp_path_factory.mktemp("fmu_x")
    with zipfile.ZipFile(hydro_fmu) as z:
        z.extractall(d)
    yield d
    shutil.rmtree(d, ignore_errors=True)


# Freed instances stay referenced for the whole process: pythonfmu may still call the
# logger callback held by fmpy's FMU2Slave after fmi2FreeInstance (from the garbage
# collector); a collected ctypes callback there is a segfault (seen: in a later test's GC).
_KEEPALIVE: list = []


class Instance:
    """A low-level fmpy instance with name lookup; freed without unloading the library."""

    def __init__(self, unzip_dir: Path, name: str = "h") -> None:
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(unzip_dir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)

    def init(self, **params: float) -> "Instance":
        self.fmu.enterInitializationMode()
        if params:
            self.fmu.setReal([self.vr[k] for k in params], list(params.values()))
        self.fmu.exitInitializationMode()
        return self

    def set(self, **values: float) -> None:
        self.fmu.setReal([self.vr[k] for k in values], list(values.values()))

    def real(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def free(self) -> None:
        _KEEPALIVE.append(self.fmu)
        if not getattr(self, "fatal", False):  # FMI: nothing may be called after fmi2Fatal
            self.fmu.fmi2FreeInstance(self.fmu.component)


@pytest.fixture
def instance(hydro_fmu_dir):
    made = []

    def make(name: str = "h") -> Instance:
        inst = Instance(hydro_fmu_dir, name)
        made.append(inst)
        return inst

    yield make
    for inst in made:
        inst.free()

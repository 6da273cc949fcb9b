"""Build a tiny FMI 3.0 co-simulation FMU in C (a free mass pushed by a held force) with gcc.

Used by the FMI 3.0 tests of cosim.units.fmu. Every fmi3* function fmpy's FMU3Slave looks
up is exported; the ones the master does not use are stubs returning fmi3Error.
Variables: ``mass`` (kg, parameter), ``stop_time`` (s, parameter; past it DoStep sets
terminateSimulation; <= 0 never), input ``force`` (N), outputs ``position`` (m),
``velocity`` (m/s), Int32 output ``steps``, Boolean input ``frozen`` (held: no motion).
"""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

__all__ = ["build_fmi3_mass", "have_compiler"]

TOKEN = "{cosim-fmi3-mass-0001}"

_IMPLEMENTED = {
    "fmi3GetVersion", "fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3DoStep", "fmi3GetFloat64", "fmi3SetFloat64",
    "fmi3GetInt32", "fmi3SetInt32", "fmi3GetBoolean", "fmi3SetBoolean", "fmi3GetFMUState",
    "fmi3SetFMUState", "fmi3FreeFMUState",
}

_C = r"""
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct { double mass, stop_time, force, position, velocity; int32_t steps; bool frozen; } Model;

const char* fmi3GetVersion(void) { return "3.0"; }

void* fmi3InstantiateCoSimulation(const char* name, const char* token, const char* res, bool visible,
    bool logging, bool eventMode, bool earlyReturn, const uint32_t* req, size_t nreq, void* env,
    void* logger, void* intermediate) {
    if (strcmp(token, "TOKEN") != 0) return NULL;
    Model* m = calloc(1, sizeof(Model));
    m->mass = 1.0;
    return m;
}
void fmi3FreeInstance(void* c) { free(c); }
int fmi3EnterInitializationMode(void* c, bool tolDef, double tol, double t0, bool stopDef, double stop) { return 0; }
int fmi3ExitInitializationMode(void* c) { return 0; }
int fmi3Terminate(void* c) { return 0; }

static double* real_ref(Model* m, uint32_t vr) {
    switch (vr) { case 1: return &m->mass; case 2: return &m->force; case 3: return &m->position;
                  case 4: return &m->velocity; case 5: return &m->stop_time; default: return NULL; }
}
int fmi3GetFloat64(void* c, const uint32_t vr[], size_t n, double v[], size_t nv) {
    for (size_t i = 0; i < n; i++) { double* p = real_ref(c, vr[i]); if (!p) return 3; v[i] = *p; }
    return 0;
}
int fmi3SetFloat64(void* c, const uint32_t vr[], size_t n, const double v[], size_t nv) {
    for (size_t i = 0; i < n; i++) { double* p = real_ref(c, vr[i]); if (!p) return 3; *p = v[i]; }
    return 0;
}
int fmi3GetInt32(void* c, const uint32_t vr[], size_t n, int32_t v[], size_t nv) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != 6) return 3; v[i] = ((Model*)c)->steps; }
    return 0;
}
int fmi3SetInt32(void* c, const uint32_t vr[], size_t n, const int32_t v[], size_t nv) { return 3; }
int fmi3GetBoolean(void* c, const uint32_t vr[], size_t n, bool v[], size_t nv) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != 7) return 3; v[i] = ((Model*)c)->frozen; }
    return 0;
}
int fmi3SetBoolean(void* c, const uint32_t vr[], size_t n, const bool v[], size_t nv) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != 7) return 3; ((Model*)c)->frozen = v[i]; }
    return 0;
}
int fmi3DoStep(void* c, double t, double h, bool noSet, bool* eventNeeded, bool* terminate,
               bool* early, double* last) {
    Model* m = c;
    *eventNeeded = false; *early = false; *terminate = false; *last = t + h;
    if (m->stop_time > 0 && t + h > m->stop_time + 1e-12) { *terminate = true; *last = t; return 0; }
    if (!m->frozen) {
        double a = m->force / m->mass;
        m->position += m->velocity * h + 0.5 * a * h * h;
        m->velocity += a * h;
    }
    m->steps += 1;
    return 0;
}
int fmi3GetFMUState(void* c, void** s) {
    if (*s == NULL) *s = malloc(sizeof(Model));
    memcpy(*s, c, sizeof(Model));
    return 0;
}
int fmi3SetFMUState(void* c, void* s) { memcpy(c, s, sizeof(Model)); return 0; }
int fmi3FreeFMUState(void* c, void** s) { free(*s); *s = NULL; return 0; }
"""

_XML = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="cosim_fmi3_mass" instantiationToken="{TOKEN}">
  <CoSimulation modelIdentifier="cosim_fmi3_mass" canGetAndSetFMUState="true"
                canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions><Unit name="N"/><Unit name="m"/><Unit name="m/s"/><Unit name="kg"/></UnitDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="mass" valueReference="1" causality="parameter" variability="fixed" start="1" unit="kg"/>
    <Float64 name="force" valueReference="2" causality="input" start="0" unit="N"/>
    <Float64 name="position" valueReference="3" causality="output" unit="m"/>
    <Float64 name="velocity" valueReference="4" causality="output" unit="m/s"/>
    <Float64 name="stop_time" valueReference="5" causality="parameter" variability="fixed" start="0"/>
    <Int32 name="steps" valueReference="6" causality="output" variability="discrete"/>
    <Boolean name="frozen" valueReference="7" causality="input" variability="discrete" start="false"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3"/><Output valueReference="4"/><Output valueReference="6"/>
  </ModelStructure>
</fmiModelDescription>
"""


def have_compiler() -> bool:
    return shutil.which("gcc") is not None


def build_fmi3_mass(out_dir: Path) -> Path:
    """Compile and zip the FMU into out_dir; returns the .fmu path."""
    from fmpy import platform_tuple, sharedLibraryExtension
    from fmpy.fmi3 import FMU3Slave

    out_dir = Path(out_dir)
    names = sorted(n for n in dir(FMU3Slave) if n.startswith("fmi3") and callable(getattr(FMU3Slave, n)))
    stubs = "\n".join(f"int {n}(void) {{ return 3; }}" for n in names if n not in _IMPLEMENTED)
    src = out_dir / "cosim_fmi3_mass.c"
    src.write_text(_C.replace("TOKEN", TOKEN) + "\n" + stubs + "\n")
    lib = out_dir / f"cosim_fmi3_mass{sharedLibraryExtension}"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-o", str(lib), str(src)], check=True, capture_output=True)
    fmu = out_dir / "cosim_fmi3_mass.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", _XML)
        z.write(lib, f"binaries/{platform_tuple}/cosim_fmi3_mass{sharedLibraryExtension}")
    return fmu

"""The FMU is self-contained: a fresh virtual environment with only fmpy and the FMU's
declared runtime packages (resources/requirements.txt) runs it and gets the forces this
process gets (reference: the same input history run in-process).

A pythonfmu instance still alive when the interpreter shuts down can abort the process
("corrupted double-linked list", seen here): hosts must terminate and free instances
before exit, as the script below does."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
import zipfile

import pytest

SCRIPT = r'''
import json, math, sys
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
d = extract(path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="fresh")
fmu.instantiate(); fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode(); fmu.exitInitializationMode()
xs = [vr[f"cylinder[{i}].displacement"] for i in range(1, 7)]
vs = [vr[f"cylinder[{i}].velocity"] for i in range(1, 7)]
fs = [vr[f"cylinder[{i}].force"] for i in range(1, 7)]
out = []
for n in range(200):
    t = n * 1e-3
    fmu.setReal(xs + vs, [0.02 * math.sin(6 * t + i) for i in range(6)] + [0.12 * math.cos(6 * t + i) for i in range(6)])
    fmu.doStep(currentCommunicationPoint=t, communicationStepSize=1e-3)
    out.append(fmu.getReal(fs))
fmu.terminate()
fmu.fmi2FreeInstance(fmu.component)  # before interpreter exit: see test docstring
print(json.dumps(out))
'''


@pytest.mark.slow
def test_fmu_runs_in_fresh_venv_with_declared_packages_only(hydro_fmu, tmp_path):
    reqs = zipfile.ZipFile(hydro_fmu).read("resources/requirements.txt").decode().split()
    assert set(reqs) == {"numpy", "numba"}
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "fmpy", *reqs], check=True,
                   timeout=900)
    listed = subprocess.run([str(py), "-m", "pip", "list", "--format=json"], check=True,
                            capture_output=True, text=True).stdout
    names = {p["name"].lower() for p in json.loads(listed)}
    assert not names & {"hydrocosim", "pythonfmu", "pydantic", "pybullet", "scipy"}
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["HYDROPNEUMATIC_FMU_CACHE"] = str(tmp_path / "cache")
    res = subprocess.run([str(py), str(script), str(hydro_fmu)], capture_output=True, text=True,
                         cwd=tmp_path, env=env, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    fresh = json.loads(res.stdout.strip().splitlines()[-1])
    # the same history here, through the same FMU file
    here = subprocess.run([sys.executable, str(script), str(hydro_fmu)], capture_output=True,
                          text=True, cwd=tmp_path, env=env, timeout=600)
    assert here.returncode == 0, here.stderr[-3000:]
    assert fresh == json.loads(here.stdout.strip().splitlines()[-1])

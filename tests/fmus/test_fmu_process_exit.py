"""A host process that ran the FMU exits cleanly (exit code 0).

Regression: before the slave warmed its numba kernels on a thread of their own, about
one host process in three aborted at exit with heap corruption ("corrupted double-linked
list"), even after terminating and freeing the instance. Eight clean exits in a row
would happen by chance with probability (2/3)^8 < 4 % under the old behaviour. The cause
found later is pythonfmu's exit-time double release (docs/architecture.md, "Native
exit"); the warm-up thread most likely only moved the heap layout so that glibc stopped
noticing. Since then the FMU's slave installs the fix itself (fmus/pythonfmu_exit.py), so
this plain fmpy host is covered too (tests/cosim/test_fmu_exit.py)."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

HOST = r'''
import sys
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
p = sys.argv[1]
md = read_model_description(p); d = extract(p)
f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
f.instantiate(); f.setupExperiment(startTime=0.0); f.enterInitializationMode(); f.exitInitializationMode()
for n in range(50):
    f.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
f.terminate(); f.fmi2FreeInstance(f.component)
'''


@pytest.mark.slow
def test_host_process_exits_cleanly(hydro_fmu, tmp_path):
    script = tmp_path / "host.py"
    script.write_text(HOST)
    env = dict(os.environ, HYDROPNEUMATIC_FMU_CACHE=str(tmp_path / "cache"))
    codes = []
    for _ in range(8):
        res = subprocess.run([sys.executable, str(script), str(hydro_fmu)], capture_output=True,
                             text=True, env=env, timeout=600)
        codes.append((res.returncode, res.stderr[-300:]))
    assert [c for c, _ in codes] == [0] * 8, codes

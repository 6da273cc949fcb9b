"""The master's side of the pythonfmu exit fix (the cause and the fix: fmus/pythonfmu_exit.py).

``cosim.units.fmu`` installs it at import, the root conftest for the test process: every
pythonfmu library loaded in the process (by our FMU unit or through fmpy directly) gets its
static interpreter state emptied at Python exit.
"""
from fmus.pythonfmu_exit import install, loaded_pythonfmu_libraries, release_pythonfmu_states

__all__ = ["install", "loaded_pythonfmu_libraries", "release_pythonfmu_states"]

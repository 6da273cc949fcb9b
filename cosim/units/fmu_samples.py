"""Two tiny pythonfmu FMUs for tests and benchmarks: a mass and a spring-damper.

Together (``mass.force <- spring.force``, ``mass.velocity -> spring.velocity``) they are
a mass on a spring and damper to a wall, whose exact solution is known. Both integrate
exactly for inputs held over a step (so coupling errors are the master's). Signs: x, v
positive along one axis (m, m/s); ``force`` (N) is the force on the mass, positive
along +x. Both save their whole internal state in get/set FMU state.

* ``CosimSampleMass``: parameters ``mass`` (kg), ``x0`` (m), ``v0`` (m/s),
  ``stop_time`` (s; do_step returns False past it -> fmi2Discard; <= 0 never),
  ``raise_time`` (s; do_step raises past it -> fmi2Error/Fatal; <= 0 never),
  ``force_gain`` (1; -1 when the force input resists +x, e.g. a compression-positive
  cylinder force), ``bias_force`` (N, a constant force along +x, e.g. a carried weight);
  m a = force_gain * force + bias_force;
  input ``force``; outputs ``position``, ``velocity``.
* ``CosimSampleSpring``: parameters ``stiffness`` (N/m), ``damping`` (N s/m),
  ``extension0`` (m, initial extension = the mass's x0), ``stop_limit`` (m, end-stop
  threshold on |extension|); inputs ``velocity`` (of the mass), Boolean ``enabled``
  (False: the spring-damper exerts no force); outputs ``force``, ``extension`` and the
  Integer ``end_stop`` (+1 extension > stop_limit, -1 < -stop_limit, else 0).
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["MASS_SCRIPT", "SPRING_SCRIPT", "build_sample_fmus"]

MASS_SCRIPT = '''
import math
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class CosimSampleMass(Fmi2Slave):
    """A free mass pushed by a held force (exact for a held force)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass = 1.0
        self.x0 = 0.0
        self.v0 = 0.0
        self.stop_time = 0.0
        self.raise_time = 0.0
        self.force_gain = 1.0
        self.bias_force = 0.0
        self.force = 0.0
        self.position = 0.0
        self.velocity = 0.0
        self._started = False
        for n in ("mass", "x0", "v0", "stop_time", "raise_time", "force_gain", "bias_force"):
            self.register_variable(Real(n, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("force", causality=Fmi2Causality.input))
        self.register_variable(Real("position", causality=Fmi2Causality.output))
        self.register_variable(Real("velocity", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.position, self.velocity = self.x0, self.v0

    def do_step(self, current_time, step_size):
        if self.stop_time > 0 and current_time + step_size > self.stop_time + 1e-12:
            return False
        if self.raise_time > 0 and current_time + step_size > self.raise_time + 1e-12:
            raise RuntimeError("scripted failure inside the FMU")
        a = (self.force_gain * self.force + self.bias_force) / self.mass
        self.position += self.velocity * step_size + 0.5 * a * step_size * step_size
        self.velocity += a * step_size
        return True

    def _get_fmu_state(self):
        return {k: getattr(self, k) for k in ("mass", "x0", "v0", "stop_time", "raise_time",
                                              "force_gain", "bias_force", "force", "position", "velocity")}

    def _set_fmu_state(self, state):
        for k, v in state.items():
            setattr(self, k, v)
'''

SPRING_SCRIPT = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class CosimSampleSpring(Fmi2Slave):
    """A spring-damper to a wall, driven by the velocity of its free end (exact for a held velocity)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.stiffness = 100.0
        self.damping = 0.0
        self.extension0 = 0.0
        self.stop_limit = 1e9
        self.velocity = 0.0
        self.enabled = True
        self.force = 0.0
        self.extension = 0.0
        self.end_stop = 0
        for n in ("stiffness", "damping", "extension0", "stop_limit"):
            self.register_variable(Real(n, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("velocity", causality=Fmi2Causality.input))
        self.register_variable(Boolean("enabled", causality=Fmi2Causality.input))
        # force is evaluated when read, so it reflects the velocity input set last (feedthrough)
        self.register_variable(Real("force", causality=Fmi2Causality.output, getter=self._force))
        self.register_variable(Real("extension", causality=Fmi2Causality.output))
        self.register_variable(Integer("end_stop", causality=Fmi2Causality.output))

    def _force(self):
        on = 1.0 if self.enabled else 0.0
        return -on * (self.stiffness * self.extension + self.damping * self.velocity)

    def _outputs(self):
        self.force = self._force()
        lim = self.stop_limit
        self.end_stop = 1 if self.extension > lim else (-1 if self.extension < -lim else 0)

    def exit_initialization_mode(self):
        self.extension = self.extension0
        self._outputs()

    def do_step(self, current_time, step_size):
        self.extension += self.velocity * step_size
        self._outputs()
        return True

    def _get_fmu_state(self):
        return {k: getattr(self, k) for k in ("stiffness", "damping", "extension0", "stop_limit", "velocity",
                                              "enabled", "force", "extension", "end_stop")}

    def _set_fmu_state(self, state):
        for k, v in state.items():
            setattr(self, k, v)
'''


def build_sample_fmus(out_dir: str | os.PathLike) -> dict[str, Path]:
    """Build both FMUs into out_dir; returns {"mass": path, "spring": path}.

    The slave modules have unique file names (pythonfmu FMUs sharing a module name
    clash in one process).
    """
    from fmus.build import run_fmu_builder

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for key, module, text in (("mass", "cosim_sample_mass", MASS_SCRIPT), ("spring", "cosim_sample_spring", SPRING_SCRIPT)):
        src_dir = out / f"{module}_src"
        src_dir.mkdir(exist_ok=True)
        script = src_dir / f"{module}.py"
        script.write_text(text)
        # out of process: after a pythonfmu FMU was loaded here, an in-process build zips no binaries
        paths[key] = run_fmu_builder(script, out, options={"canGetAndSetFMUstate": True})
    return paths

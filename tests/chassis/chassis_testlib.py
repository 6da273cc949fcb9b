"""Helpers for the chassis tests: a linear spring-damper suspension in the loop."""
from __future__ import annotations

import numpy as np
from chassis import TrackedChassis

__all__ = ["G", "spring_loop"]

G = 9.81


def spring_loop(ch: TrackedChassis, *, k: float, c: float, x_free: float, t_end: float,
                extra=None, record=(), every: int = 1) -> dict[str, np.ndarray]:
    """Step `ch` with cylinder forces F_i = k (x_i - x_free) + c v_i (+ extra(step, i) N).

    k: N/m, c: N s/m, x_free: spring's unloaded compression (m), t_end: s. Records the
    named outputs every `every` physics steps; returns name -> array.
    """
    h = ch.params.physics_step_s
    n = int(round(t_end / h))
    rec: dict[str, list[float]] = {name: [] for name in record}
    names_x = [f"cylinder[{i}].displacement" for i in range(1, 7)]
    names_v = [f"cylinder[{i}].velocity" for i in range(1, 7)]
    names_f = [f"cylinder[{i}].force" for i in range(1, 7)]
    for s in range(n):
        for i in range(6):
            f = k * (ch.get_value(names_x[i]) - x_free) + c * ch.get_value(names_v[i])
            if extra is not None:
                f += extra(s, i)
            ch.set_value(names_f[i], f)
        ch.do_step(s * h, h)
        if s % every == 0:
            for name in record:
                rec[name].append(ch.get_value(name))
    return {name: np.array(v) for name, v in rec.items()}



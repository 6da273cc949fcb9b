"""The one registry of stepping algorithms: name -> class, each declaring its own YAML spec.

Adding an algorithm is one module (an :class:`cosim.algorithms.stepping.Algorithm`
subclass with a ``name``, a ``spec`` class on :class:`AlgorithmSpec` with a ``type``
literal equal to the name, and ``spec.build``) plus one line in :data:`ALGORITHM_TYPES`.
The scenario's ``master.algorithm`` union, the CLI's choices and
:func:`make_algorithm` all come from here.
"""
from __future__ import annotations

from cosim.algorithms.adaptive import Adaptive
from cosim.algorithms.linear_implicit import LinearImplicit
from cosim.algorithms.stepping import Algorithm, AlgorithmSpec, GaussSeidel, Iterative, Jacobi
from cosim.errors import BadInput

__all__ = ["ALGORITHM_TYPES", "ALGORITHMS", "ALGORITHM_NAMES", "AlgorithmSpec", "make_algorithm", "algorithm_specs"]

ALGORITHM_TYPES: tuple[type[Algorithm], ...] = (
    Jacobi,
    GaussSeidel,
    Iterative,
    LinearImplicit,
    Adaptive,
)

ALGORITHMS: dict[str, type[Algorithm]] = {a.name: a for a in ALGORITHM_TYPES}
ALGORITHM_NAMES: tuple[str, ...] = tuple(ALGORITHMS)


def algorithm_specs() -> tuple[type[AlgorithmSpec], ...]:
    """Every algorithm's spec class (the members of the scenario's algorithm union)."""
    return tuple(a.spec for a in ALGORITHM_TYPES)


def make_algorithm(spec: str | Algorithm) -> Algorithm:
    """An algorithm from its name (its defaults) or an instance."""
    if isinstance(spec, Algorithm):
        return spec
    try:
        return ALGORITHMS[spec]()
    except (KeyError, TypeError):
        raise BadInput(f"algorithm {spec!r} is not one of {', '.join(ALGORITHM_NAMES)}", field="algorithm") from None

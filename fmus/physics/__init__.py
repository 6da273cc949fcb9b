"""Hydropneumatic circuit physics (numba kernels; bundled into the FMU, so numpy/numba only)."""
__all__: list[str] = []

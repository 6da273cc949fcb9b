"""Process start-up: costs a run pays before its first macro step that it can skip.

numba's CPU target imports ``numba.np.arraymath`` the first time any compiled function is
loaded in a process (our chassis and FMU kernels come from numba's on-disk cache), and
that module checks once for BLAS with ``import scipy.linalg.cython_blas``. Importing it
the ordinary way runs ``scipy/linalg/__init__.py`` (array-API shims, f2py, the whole of
scipy.linalg): 0.8-1.1 s measured on the 2-core machine, for a check whose answer our
kernels do not use (they solve their small systems by hand, without numba's np.linalg).
:func:`light_blas_check` loads only the ``cython_blas`` extension module under its own
name (one shared library, ~0.07 s), so numba's check finds it and scipy.linalg stays
unimported until something asks for it (then it imports as usual and shares that module).

:class:`CollectorPaused`: Python's cyclic garbage collector paused while a run starts up
(imports, pydantic schemas, numba's typing registries: ~130 000 objects, of which ~1 800
were garbage when the loop began), resumed when its master loop begins.
"""
from __future__ import annotations

import gc
import sys

__all__ = ["light_blas_check", "CollectorPaused"]


def light_blas_check() -> bool:
    """Register ``scipy.linalg.cython_blas`` without importing scipy.linalg (module
    docstring); True if it is registered now (or was), False if left to the ordinary import
    (numba's registries already loaded, scipy.linalg imported, or no such file)."""
    name = "scipy.linalg.cython_blas"
    if name in sys.modules:
        return True
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return False
    try:
        import importlib.machinery
        import importlib.util
        from pathlib import Path

        spec = importlib.util.find_spec("scipy")
        if spec is None or not spec.submodule_search_locations:
            return False
        folder = Path(next(iter(spec.submodule_search_locations))) / "linalg"
        path = next((folder / f"cython_blas{suffix}" for suffix in importlib.machinery.EXTENSION_SUFFIXES
                     if (folder / f"cython_blas{suffix}").exists()), None)
        if path is None:
            return False
        loader = importlib.machinery.ExtensionFileLoader(name, str(path))
        mod_spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
        module = importlib.util.module_from_spec(mod_spec)
        loader.exec_module(module)
    except Exception:  # noqa: BLE001 - any surprise: numba imports scipy.linalg itself, as without this
        return False
    sys.modules[name] = module
    return True


class CollectorPaused:
    """Pauses the cyclic garbage collector (gc.disable) from its construction to the start
    of the run it observes (the master calls ``start`` just before the first macro step).

    A one-step `cosim run` spent 0.06-0.09 s in ~300 collections over the objects its start-up
    allocates (measured with gc.callbacks), nearly all of them alive for the whole run. At the
    start, the collector is re-enabled (if it was enabled before) with everything alive in the
    permanent generation (gc.freeze: the loop's collections do not traverse the start-up's
    objects); at the run's finish they are handed back to the collector (gc.unfreeze), so a
    process running several runs (tests, scripts) keeps collecting them. Nothing is frozen if
    something else froze objects before (its freeze is not ours to undo). An observer that
    reads nothing; :meth:`resume` (idempotent) ends the pause for a run that never starts.
    """

    def __init__(self) -> None:
        self._enabled = gc.isenabled()
        self._freeze = gc.get_freeze_count() == 0
        self._state = "paused"
        gc.disable()

    def resume(self) -> None:
        """End the pause: unfreeze what start froze, re-enable the collector if it was on."""
        if self._state == "started" and self._freeze:
            gc.unfreeze()
        if self._state != "done" and self._enabled:
            gc.enable()
        self._state = "done"

    def needs(self, available: list[str]) -> list[str]:
        return []

    def start(self, info: object) -> None:
        if self._state != "paused":
            return
        if self._freeze:
            gc.freeze()
        if self._enabled:
            gc.enable()
        self._state = "started"

    def observe(self, n: int, t: float, row: list) -> None:
        pass

    def observe_block(self, rows: object) -> None:
        pass

    def finish(self, result: object) -> None:
        self.resume()

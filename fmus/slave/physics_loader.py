"""Load the bundled physics inside an FMU: from a stable per-user copy, kernels warmed.

Bundled into the FMU's resources (as ``<physics package>_loader.py``) and used by both
slaves (FMI 2.0 and 3.0). Runtime needs: numpy, numba.
"""
from __future__ import annotations

import importlib
import os
import shutil
import sys
import threading
from pathlib import Path

__all__ = ["load"]


def _physics_root(here: Path, pkg: str) -> Path:
    """Folder to import the physics from: a stable per-user copy so numba's cache is reused.

    numba keys its on-disk cache on the source file's path; fmpy extracts every FMU
    instance to a new temporary folder, which would recompile the kernels (seconds) per
    instantiation. The package name carries a content hash, so the copy never goes stale.
    """
    root = Path(os.environ.get("HYDROPNEUMATIC_FMU_CACHE", Path.home() / ".cache" / "hydropneumatic-fmu"))
    try:
        dst = root / pkg
        if not (dst / "__init__.py").exists():
            root.mkdir(parents=True, exist_ok=True)
            tmp = root / f".{pkg}.{os.getpid()}.{threading.get_ident()}.tmp"
            shutil.rmtree(tmp, ignore_errors=True)
            shutil.copytree(here / pkg, tmp)
            try:
                os.replace(tmp, dst)
            except OSError:  # another process won the race: its copy is identical
                shutil.rmtree(tmp, ignore_errors=True)
        return root
    except OSError:
        return here


def load(here: Path, manifest: dict):
    """Import the physics named in the manifest; returns (circuit, layout, interface) modules.

    here: the FMU's resources folder; manifest: its manifest.json as a dict.
    """
    pkg = manifest["physics_package"]
    root = str(_physics_root(here, pkg))
    # first, ahead of the FMU's resources folder (which pythonfmu put first and which holds
    # a copy of the same package): imported from there, numba would recompile per folder
    while root in sys.path:
        sys.path.remove(root)
    sys.path.insert(0, root)
    mods = tuple(importlib.import_module(f"{pkg}.{m}") for m in ("circuit", "layout", "interface"))

    def warm() -> None:
        import numpy as np

        c = mods[0].Circuit(np.array([p["default"] for p in manifest["parameters"]]))
        c.initialize()
        c.step(1e-3)
        c.outputs()

    # Load (or compile) the numba kernels now, on a plain Python thread. Loaded for the
    # first time from inside pythonfmu's C++ call, they left the heap corrupted at process
    # exit in about 1 run in 3 ("corrupted double-linked list" in libgfortran's atexit);
    # warmed on their own thread, 0 of 30. It also moves numba's load or compile time into
    # instantiation, where a sweep expects to pay it.
    t = threading.Thread(target=warm, name="hydropneumatic-warm")
    t.start()
    t.join()
    return mods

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

import numpy as np

__all__ = ["load", "CircuitAccess"]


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


class CircuitAccess:
    """What both slaves share: variable accessors on ``self.circuit``, the parameter check
    and the whole-state save/restore. A slave mixes it in before its pythonfmu base class
    and sets ``self.circuit`` (a physics Circuit), ``self._initialized`` and ``self._manifest``.
    """

    def _par_getter(self, i, kind=float):
        return lambda: kind(self.circuit.par[i])

    def _par_setter(self, i):
        def setter(value):
            if not self._initialized:  # parameters are fixed after initialisation
                self.circuit.par[i] = float(value)
        return setter

    def _precharge_volume(self):
        """V0 = A1 L (m3) from the current parameters."""
        par, names = self.circuit.par, [p["name"] for p in self._manifest["parameters"]]
        bore = par[names.index("bore_diameter")]
        return float(0.7853981633974483 * bore * bore * par[names.index("gas_chamber_length")])

    def _in_getter(self, idx, kind=float):
        return lambda: kind(self.circuit.inputs[idx])

    def _index_ports(self, interface):
        """value reference -> slot of each Real input and of each output by kind ("Real",
        "Integer"), for the bulk paths below (call after registering the variables)."""
        ins = {p.name: p.index for p in interface.INPUTS if p.kind != "Boolean"}
        outs = {p.name: (p.kind, p.index) for p in interface.OUTPUTS}
        self._vr_slots = {"in": {vr: ins[v.name] for vr, v in self.vars.items() if v.name in ins}}
        for kind in ("Real", "Integer"):
            self._vr_slots[kind] = {vr: outs[v.name][1] for vr, v in self.vars.items()
                                    if v.name in outs and outs[v.name][0] == kind}
        self._slot_cache = {k: {} for k in self._vr_slots}
        self._slot_last = {k: (None, None) for k in self._vr_slots}

    def _slots(self, vrs, table):
        """Slot index (a slice or an array) for value references vrs if all are in table ("in",
        "Real", "Integer"), else None.
        Cached per reference list (a host asks for the same lists every step): the list
        asked for last is checked first (one list comparison), then a cache keyed by
        length and ends (cheaper than hashing the list)."""
        last = self._slot_last[table]
        if vrs == last[0]:
            return last[1]
        cache = self._slot_cache[table]
        n = len(vrs)
        if not n:
            return None
        hit = cache.get((n, vrs[0], vrs[-1]))
        if hit is None or hit[0] != vrs:
            slots = self._vr_slots[table]
            if not all(vr in slots for vr in vrs):
                return None
            if len(cache) > 256:  # bounded: a host that asks for ever new lists
                cache.clear()
            idx = [slots[vr] for vr in vrs]
            # a run of slots in order: a slice (a third of a fancy index's cost to write into)
            key = slice(idx[0], idx[-1] + 1) if idx == list(range(idx[0], idx[0] + n)) else np.array(idx, dtype=np.intp)
            hit = cache[(n, vrs[0], vrs[-1])] = (list(vrs), key)
        self._slot_last[table] = hit
        return hit[1]

    def _set_inputs_fast(self, vrs, values, generic):
        """Real inputs straight into the circuit's input array: the generic path (a type check
        and a setter closure per value) was a third of an FMU step's host-side cost. Anything
        else (parameters, unknown references) takes the generic path with its checks."""
        idx = self._slots(vrs, "in")
        if idx is None:
            return generic(vrs, values)
        self.circuit.inputs[idx] = values
        self.circuit._dirty = True

    def _get_outputs_fast(self, vrs, kind, generic):
        """Outputs of one kind ("Real" or "Integer") in one array read: pythonfmu's generic
        getter (a type check, a getter closure and an outputs() call per value) was a third
        of a coupled step's cost. Anything else (parameters, inputs) takes the generic path."""
        idx = self._slots(vrs, kind)
        if idx is None:
            return generic(vrs)
        vals = self.circuit.outputs()[idx]
        # same values as the per-variable getters: float(v), or int(v) truncating
        return vals.tolist() if kind == "Real" else vals.astype(np.int64).tolist()

    def _in_setter(self, idx):
        return lambda value: self.circuit.set_input(idx, float(value))

    def _out_getter(self, idx, kind=float):
        return lambda: kind(self.circuit.outputs()[idx])

    def _parameter_problems(self, interface):
        """Bounds from the manifest (the pydantic model's) plus the physics' consistency rules."""
        par = self.circuit.par
        problems = []
        for i, p in enumerate(self._manifest["parameters"]):
            v = par[i]
            if not (v == v) or v in (float("inf"), float("-inf")):
                problems.append(f"{p['name']} = {v} is not finite")
            elif "gt" in p and not v > p["gt"]:
                problems.append(f"{p['name']} = {v} must be > {p['gt']}")
            elif "ge" in p and not v >= p["ge"]:
                problems.append(f"{p['name']} = {v} must be >= {p['ge']}")
            elif "le" in p and not v <= p["le"]:
                problems.append(f"{p['name']} = {v} must be <= {p['le']}")
        return problems + interface.consistency_problems(par)

    def _initialize_checked(self, interface, error_status):
        """Check the parameters, then put the circuit at rest; error_status: the FMI
        version's Error status for the log. Raises ValueError (pythonfmu: fatal) if invalid."""
        problems = self._parameter_problems(interface)
        if problems:
            msg = "invalid parameters: " + "; ".join(problems)
            self.log(msg, error_status)
            raise ValueError(msg)
        self.circuit.initialize()
        self._initialized = True

    # the whole internal state, not only registered variables (pythonfmu's default)
    def _get_fmu_state(self):
        c = self.circuit
        return {"state": c.state.tolist(), "inputs": c.inputs.tolist(), "par": c.par.tolist(),
                "initialized": self._initialized}

    def _set_fmu_state(self, state):
        c = self.circuit
        c.par[:] = np.asarray(state["par"], dtype=np.float64)
        c.inputs[:] = np.asarray(state["inputs"], dtype=np.float64)
        c.set_state(np.asarray(state["state"], dtype=np.float64))
        self._initialized = bool(state["initialized"])

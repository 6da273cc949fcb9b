"""An FMU as a unit: FMI 2.0 and 3.0 co-simulation on fmpy's low-level bindings.

Variables are looked up by name in the model description (Real/Float64, Integer/Int32,
Boolean); values are whatever SI units the FMU declares. Every FMI call goes through
:meth:`FMUUnit._check` (the one place statuses are judged): OK and warning pass;
discard (fmi2Discard, e.g. a pythonfmu ``do_step`` returning False) or a terminate
request (fmi3DoStep's terminateSimulation) is a clean stop, raised as
:class:`cosim.errors.UnitError` with the simulation time; error, fatal and pending raise
:class:`cosim.errors.FMICallError` with the FMU's last log lines. After Error the
instance is only freed (no fmi2Terminate); after Fatal it is left alone (FMI forbids any
further call, and freeing a fatal pythonfmu instance corrupts the interpreter: measured,
a segfault in a later garbage collection).

Speed: the hot path (set inputs, doStep, get outputs) calls fmpy's raw ctypes
functions with value-reference and value arrays allocated once per getter/setter.

Libraries: each FMU file is extracted once per process (into a temporary folder
``cosim-fmu-<pid>-*`` removed at exit, or by a later process once <pid> is gone) and its shared library is never unloaded, because unloading and reloading
pythonfmu libraries in one process segfaults intermittently in dlclose (see
docs of the FMI probe); a second unit of the same FMU shares the loaded library.
``terminate`` frees the instance only. Before the process exits, pythonfmu libraries get
their static interpreter state emptied (:mod:`fmus.pythonfmu_exit`: without it their exit
handlers release a freed block and corrupt the heap).
"""
from __future__ import annotations

import atexit
import collections
import ctypes
import importlib
import json
import operator
import os
import shutil
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cosim.connections import closest
from cosim.errors import BadInput, FMICallError, FMUError, UnitError
from cosim.fmi.calls import STATUS, value_call
from cosim.fmi.description import read_description, read_fmu_variables, variable_infos
from cosim.startup import light_blas_check
from cosim.units import fmu_exit as _fmu_exit
from cosim.units.base import UnitBase, UnitKernel, Value, VariableInfo

__all__ = ["FMUUnit", "read_fmu_variables"]

_STATUS = STATUS

# memoryview formats of the value arrays (make_getter)
_VIEW_FORMAT = {ctypes.c_double: "d", ctypes.c_int: "i", ctypes.c_int32: "i", ctypes.c_bool: "?"}
# realpath -> (mtime, unzip dir): one extraction per FMU file per process
_EXTRACTED: dict[str, tuple[float, str]] = {}
_TEMP_DIRS: list[str] = []
# ctypes callbacks handed to FMU instances live as long as the process: an FMU may call
# its logger after fmi2FreeInstance (pythonfmu does, from the garbage collector), and a
# collected CFUNCTYPE there is a segfault
_KEEPALIVE: list[Any] = []


def _cleanup() -> None:
    for d in _TEMP_DIRS:
        shutil.rmtree(d, ignore_errors=True)


atexit.register(_cleanup)
# empties pythonfmu's static interpreter state before the C exit handlers (registered
# after _cleanup, so it runs first): the root cause of heap corruption at exit, see
# fmus/pythonfmu_exit.py
_fmu_exit.install()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_extractions() -> None:
    """Remove extraction folders of processes that are gone (a worker killed or ended
    with os._exit never runs its atexit cleanup); folders are named cosim-fmu-<pid>-*."""
    root = Path(tempfile.gettempdir())
    for d in root.glob("cosim-fmu-*-*"):
        parts = d.name.split("-")
        if len(parts) >= 4 and parts[2].isdigit() and int(parts[2]) != os.getpid() and not _pid_alive(int(parts[2])):
            shutil.rmtree(d, ignore_errors=True)


def _extract(path: Path) -> str:
    from fmpy import extract

    if not _EXTRACTED:
        _remove_stale_extractions()
    key = os.path.realpath(path)
    mtime = os.path.getmtime(key)
    got = _EXTRACTED.get(key)
    if got is not None and got[0] == mtime:
        return got[1]
    # a rebuilt FMU gets a new folder; the old library stays loaded (never unloaded)
    d = tempfile.mkdtemp(prefix=f"cosim-fmu-{os.getpid()}-")
    _TEMP_DIRS.append(d)
    try:
        extract(key, unzipdir=d)
    except Exception as exc:  # noqa: BLE001 - fmpy raises plain exceptions for bad archives
        raise FMUError(f"{path}: cannot extract the FMU ({exc})", path=str(path)) from None
    _EXTRACTED[key] = (mtime, d)
    return d


class FMUUnit(UnitBase):
    """A co-simulation FMU (FMI 2.0 or 3.0) as a unit.

    path: the .fmu file; name: unit name (default: model identifier); parameters:
    name -> value applied in initialisation mode (parameters or inputs; checked
    against the model description with the closest names on a typo); logging: ask the
    FMU for debug logging (its messages are kept for error reports either way).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        name: str | None = None,
        parameters: Mapping[str, Value] | None = None,
        logging: bool = False,
    ) -> None:
        self.path = Path(path)
        md = read_description(self.path, need_binary=False)  # archive, version, co-simulation (the binary: at setup)
        self.md = md
        self.fmi3 = md.fmiVersion.startswith("3")
        self.name = name or md.coSimulation.modelIdentifier
        self.can_rollback = bool(md.coSimulation.canGetAndSetFMUstate)
        self._vars, self._refs = variable_infos(md)
        self.parameters = dict(parameters or {})
        for k in self.parameters:
            self._ref(k, writable=True)
        self.logging = logging
        self.log: collections.deque[str] = collections.deque(maxlen=20)
        self._fmu = None
        self._c = None
        self._unzip: str | None = None
        self._t = 0.0
        self._initialized = False
        self._broken = 0  # 3: an FMI call returned Error, 4: Fatal
        self._raw_fns: dict[str, Any] = {}
        self._pydll: Any = None
        self._cp = None  # the instance as a c_void_p (raw calls)
        self._do_step = None
        self._io_cache: dict[tuple[str, tuple[str, ...]], Any] = {}  # get/set's compiled accessors

    def add_start_values(self, values: Mapping[str, Value]) -> None:
        """More start values (parameters or inputs), applied in initialisation mode like
        ``parameters``; before ``setup`` only (BadInput on an unknown or read-only name)."""
        for k in values:
            self._ref(k, writable=True)
        self.parameters.update(values)

    # --- model description ---------------------------------------------------------
    def variables(self) -> dict[str, VariableInfo]:
        return dict(self._vars)

    @property
    def direct_feedthrough(self) -> bool | None:
        """Whether an output depends directly on an input, from ModelStructure: True if
        some output lists an input among its dependencies or lists none at all (FMI: a
        missing dependencies attribute means "may depend on every input", as pythonfmu
        writes it), False if every output declares its dependencies and none is an
        input. Units with True belong in ``Master(feedthrough=[...])``."""
        outs = getattr(self.md, "outputs", None) or []
        if not outs:
            return None
        for o in outs:
            if o.dependencies is None:
                return True
            if any(d.causality == "input" for d in o.dependencies):
                return True
        return False

    def _ref(self, name: str, writable: bool = False) -> tuple[str, int]:
        try:
            ref = self._refs[name]
        except KeyError:
            hint = closest(name, self._refs)
            raise BadInput(
                f"{self.path}: FMU {self.name!r} has no variable {name!r}; closest: {', '.join(hint)}",
                field=name,
            ) from None
        if writable and self._vars[name].causality not in ("parameter", "input", "structuralParameter"):
            raise BadInput(
                f"{self.path}: {name!r} is a{'n' if self._vars[name].causality[0] in 'aeiou' else ''} "
                f"{self._vars[name].causality}, only parameters and inputs can be set",
                field=name,
            )
        return ref

    # --- the one place FMI statuses are judged ------------------------------------------
    def _check(self, function: str, status: int) -> None:
        """Raise for any status other than OK/warning (see module docstring)."""
        if status <= 1:
            return
        label = _STATUS[status] if 0 <= status < len(_STATUS) else f"illegal status {status}"
        log = " | ".join(self.log)
        if status == 2:
            raise UnitError(
                f"{self.name}: {function} returned Discard at t = {self._t:.9g} s (the FMU asked to stop)"
                + (f"; FMU log: {log}" if log else ""),
                unit=self.name,
                time=self._t,
            )
        # FMI: after Error only FreeInstance is allowed; after Fatal no call at all
        self._broken = max(self._broken, status if status in (3, 4) else 3)
        raise FMICallError(instance=self.name, function=f"{function} at t = {self._t:.9g} s", status=label, log=log)

    def _call(self, function: str, *args: Any) -> None:
        self._check(function, self._fn(function)(*args))

    def _fn(self, function: str):
        return self._fmu._functions[function]

    def _raw(self, function: str):
        """The C function without ctypes argument conversion (about 1.5 us less per call):
        callers pass ctypes objects only (c_void_p instance, arrays, c_size_t, c_double).

        For a pythonfmu FMU the function comes from a ctypes.PyDLL handle on the same
        loaded library (no unload/reload: dlopen of a loaded path returns it): the call
        keeps the GIL, which the FMU takes again at once anyway (measured: ~0.1 us less
        CPU per call); any other FMU's calls release the GIL as usual."""
        f = self._raw_fns.get(function)
        if f is None:
            if self._pydll is None:
                tool = (self.md.generationTool or "").lower()
                self._pydll = ctypes.PyDLL(self._fmu.dll._name) if tool.startswith("pythonfmu") else self._fmu.dll
            f = self._pydll[function]  # a new function object: fmpy's keeps its argtypes
            f.restype = ctypes.c_int
            f.argtypes = None
            self._raw_fns[function] = f
        return f

    # --- lifecycle ---------------------------------------------------------------------
    def _loggers(self):
        """FMI 2 and FMI 3 logger functions appending to ``self.log`` (closures: they must
        not keep the unit alive, they outlive it)."""
        log = self.log

        def add(status: int, message: bytes) -> None:
            log.append(f"[{_STATUS[status] if 0 <= status < 6 else status}] {message.decode('utf-8', 'replace')}")

        return (lambda env, inst, status, cat, msg: add(status, msg)), (lambda env, status, cat, msg: add(status, msg))

    def setup(self, start_time: float) -> None:
        if self._c is not None:
            raise UnitError(f"{self.name}: setup called twice (one run per unit)", unit=self.name)
        unzip = self._unzip = _extract(self.path)
        md = self.md
        light_blas_check()  # a Python FMU's numba kernels load in this process (cosim.startup)
        self._t = float(start_time)
        try:
            if self.fmi3:
                from fmpy.fmi3 import FMU3Slave

                self._fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
            else:
                from fmpy.fmi2 import FMU2Slave

                self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain exceptions (missing binary for this platform...)
            raise FMUError(f"{self.path}: cannot load the FMU's library ({exc})", path=str(self.path)) from None
        fmu = self._fmu
        if self.fmi3:
            from fmpy.fmi3 import fmi3LogMessageCallback

            self._log_cb = fmi3LogMessageCallback(self._loggers()[1])
            _KEEPALIVE.append(self._log_cb)
            self._c = fmu.fmi3InstantiateCoSimulation(
                self.name.encode(), md.guid.encode(), (os.path.join(unzip, "resources") + os.path.sep).encode(),
                False, self.logging, False, False, None, 0, None, self._log_cb, _intermediate_type()(),
            )
        else:
            from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free
            from fmpy.logging import addLoggerProxy

            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(self._loggers()[0])
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(ctypes.byref(cb))
            self._callbacks = cb
            _KEEPALIVE.append(cb)
            self._c = fmu.fmi2Instantiate(
                self.name.encode(), 1, md.guid.encode(), Path(unzip, "resources").as_uri().encode(),
                ctypes.byref(cb), False, self.logging,
            )
        if not self._c:
            self._c = None
            raise FMICallError(instance=self.name, function="instantiate", status="NULL instance", log=" | ".join(self.log))
        self._cp = ctypes.c_void_p(self._c)
        if not self.fmi3:
            self._do_step = self._raw("fmi2DoStep")
        if self.fmi3:
            self._call("fmi3EnterInitializationMode", self._c, False, 0.0, self._t, False, 0.0)
            self._prepare_step3()
        else:
            self._call("fmi2SetupExperiment", self._c, False, 0.0, self._t, False, 0.0)
            self._call("fmi2EnterInitializationMode", self._c)
        if self.parameters:
            self.set(self.parameters)

    def initialize(self) -> None:
        self._call("fmi3ExitInitializationMode" if self.fmi3 else "fmi2ExitInitializationMode", self._c)
        self._initialized = True

    def terminate(self) -> None:
        if self._c is None:
            return
        c, self._c = self._c, None
        if self._broken == 4:
            return  # after fmi2Fatal not even FreeInstance may be called: the instance is leaked
        try:
            if self._initialized and not self._broken:
                self._initialized = False
                st = self._fn("fmi3Terminate" if self.fmi3 else "fmi2Terminate")(c)
                if st > 1:
                    self.log.append(f"terminate returned {_STATUS[st] if st < 6 else st}")
        finally:
            self._fn("fmi3FreeInstance" if self.fmi3 else "fmi2FreeInstance")(c)
        # the library stays loaded on purpose (module docstring)

    # --- stepping ----------------------------------------------------------------------
    def _prepare_step3(self) -> None:
        self._ev = ctypes.c_bool(False)
        self._term = ctypes.c_bool(False)
        self._early = ctypes.c_bool(False)
        self._last = ctypes.c_double(0.0)
        self._refs3 = tuple(ctypes.byref(x) for x in (self._ev, self._term, self._early, self._last))

    def step(self, t: float, h: float) -> None:
        self._t = t
        if self.fmi3:
            st = self._fn("fmi3DoStep")(self._c, t, h, False, *self._refs3)
            if st > 1:
                self._check("fmi3DoStep", st)
            if self._term.value:
                self._t = self._last.value
                raise UnitError(
                    f"{self.name}: the FMU asked to terminate at t = {self._last.value:.9g} s", unit=self.name, time=self._last.value
                )
            return
        st = self._do_step(self._cp, ctypes.c_double(t), ctypes.c_double(h), 1)
        if st:
            self._check("fmi2DoStep", st)

    def make_stepper(self):
        if self.fmi3:
            return self.step
        raw, cp, check = self._do_step, self._cp, self._check
        unit = self
        t_obj, h_obj = ctypes.c_double(), ctypes.c_double()  # reused: setting .value is cheaper than a new c_double

        def step2(t: float, h: float) -> None:
            unit._t = t
            t_obj.value = t
            h_obj.value = h
            st = raw(cp, t_obj, h_obj, 1)
            if st:
                check("fmi2DoStep", st)

        return step2

    # --- values ------------------------------------------------------------------------
    def _typed_groups(self, names: Sequence[str]) -> dict[str, tuple[list[int], list[int]]]:
        groups: dict[str, tuple[list[int], list[int]]] = {}
        for pos, n in enumerate(names):
            typ, vr = self._ref(n)
            g = groups.setdefault(typ, ([], []))
            g[0].append(pos)
            g[1].append(vr)
        return groups

    def _io(self, typ: str, write: bool):
        """(raw function name, ctypes value type, extra nValues argument?) for a type (cosim.fmi.calls)."""
        return value_call(self.fmi3, typ, write)

    def make_getter(self, names: Sequence[str]):
        names = list(names)
        groups = self._typed_groups(names)
        calls = []
        for typ, (positions, vrs) in groups.items():
            fname, ctype, nvals = self._io(typ, False)
            n = len(vrs)
            vr_arr = (ctypes.c_uint32 * n)(*vrs)
            val_arr = (ctype * n)()
            # values leave through a memoryview of the array: its tolist is ~0.6 us cheaper
            # than a ctypes slice for 40 doubles; booleans become bool
            view = memoryview(val_arr).cast("B").cast(_VIEW_FORMAT[ctype])
            read = view.tolist if typ != "Boolean" else (lambda v=view: [bool(x) for x in v.tolist()])
            calls.append((fname, self._raw(fname), vr_arr, ctypes.c_size_t(n), val_arr, positions, nvals, read))
        check = self._check
        c = self._cp
        if not calls:
            return lambda: []
        if len(calls) == 1:
            fname, fn, vr_arr, n, val_arr, _, nvals, read = calls[0]
            if nvals:
                def get_one3() -> list[Value]:
                    st = fn(c, vr_arr, n, val_arr, n)
                    if st:
                        check(fname, st)
                    return read()

                return get_one3

            def get_one() -> list[Value]:
                st = fn(c, vr_arr, n, val_arr)
                if st:
                    check(fname, st)
                return read()

            return get_one
        # several types: read each group, concatenate, then put the values back in the
        # order of names with one C-level itemgetter (a per-value Python loop cost ~3 us)
        order = [p for call in calls for p in call[5]]
        perm = [0] * len(order)
        for k, p in enumerate(order):
            perm[p] = k

        def get_grouped() -> list[Value]:
            vals: list[Value] = []
            for fname, fn, vr_arr, n, val_arr, _, nvals, read in calls:
                st = fn(c, vr_arr, n, val_arr, n) if nvals else fn(c, vr_arr, n, val_arr)
                if st:
                    check(fname, st)
                vals += read()
            return vals

        if perm == list(range(len(perm))):  # names already grouped by type (the master asks so)
            return get_grouped
        pick = operator.itemgetter(*perm)
        return lambda: list(pick(get_grouped()))

    def make_setter(self, names: Sequence[str]):
        names = list(names)
        for n in names:
            self._ref(n, writable=True)
        groups = self._typed_groups(names)
        calls = []
        for typ, (positions, vrs) in groups.items():
            fname, ctype, nvals = self._io(typ, True)
            n = len(vrs)
            calls.append((fname, self._raw(fname), (ctypes.c_uint32 * n)(*vrs), ctypes.c_size_t(n), (ctype * n)(), positions, typ, nvals))
        check = self._check
        c = self._cp
        if len(calls) == 1 and calls[0][6] == "Real" and not calls[0][7]:
            fname, fn, vr_arr, n, val_arr, _, _, _ = calls[0]

            def set_reals(values: Sequence[Value]) -> None:
                val_arr[:] = values
                st = fn(c, vr_arr, n, val_arr)
                if st:
                    check(fname, st)

            return set_reals

        def set_mixed(values: Sequence[Value]) -> None:
            for fname, fn, vr_arr, n, val_arr, positions, typ, nvals in calls:
                if typ == "Real":
                    val_arr[:] = [float(values[p]) for p in positions]
                else:
                    val_arr[:] = [int(values[p]) for p in positions]
                st = fn(c, vr_arr, n, val_arr, n) if nvals else fn(c, vr_arr, n, val_arr)
                if st:
                    check(fname, st)

        return set_mixed

    def _need_instance(self) -> None:
        if self._c is None:
            raise UnitError(f"{self.name}: not set up (call setup first) or already terminated", unit=self.name)

    def set(self, values: dict[str, Value]) -> None:
        self._need_instance()
        if values:
            self._cached("set", tuple(values), self.make_setter)(list(values.values()))

    def get(self, names: list[str]) -> list[Value]:
        self._need_instance()
        return self._cached("get", tuple(names), self.make_getter)() if names else []

    def _cached(self, kind: str, names: tuple[str, ...], make):
        """The compiled getter/setter of names, made once (a caller of get/set with the same
        names each step would otherwise build its ctypes arrays every time)."""
        cache = self._io_cache
        fn = cache.get((kind, names))
        if fn is None:
            if len(cache) > 64:
                cache.clear()
            fn = cache[(kind, names)] = make(list(names))
        return fn

    # --- compiled loop ---------------------------------------------------------------------
    def compiled_kernel(self) -> UnitKernel | None:
        """Our hydropneumatic FMU's own bundled physics as compiled functions, on its state.

        Only for an FMU that carries the physics package with a ``kernel`` module in its
        resources (manifest.json's ``physics_package``, the FMU built by fmus.build), FMI 2.0,
        initialised, able to serialize its state; None otherwise (any other FMU is stepped
        through FMI). The state, inputs and parameters cross by FMI's own state
        serialization (fmi2SerializeFMUstate: the slave's JSON of its arrays), and go back
        the same way in ``commit``, so the instance is the one a plain FMI run would leave."""
        md = self.md
        if (self.fmi3 or not self._initialized or self._broken or self._unzip is None
                or not md.coSimulation.canSerializeFMUstate):
            return None
        try:
            manifest = json.loads(Path(self._unzip, "resources", "manifest.json").read_text())
            pkg = manifest["physics_package"]
        except (OSError, ValueError, KeyError, TypeError):
            return None
        if pkg not in sys.modules:  # the slave imports its physics when instantiated
            return None
        try:
            kernel = importlib.import_module(f"{pkg}.kernel")
            interface = importlib.import_module(f"{pkg}.interface")
            layout = importlib.import_module(f"{pkg}.layout")
        except ImportError:  # an FMU built before the physics had a kernel module
            return None
        d = json.loads(self._serialized_state())
        st = np.array(d["state"], dtype=np.float64)
        fp = np.array(d["par"], dtype=np.float64)
        u = np.array(d["inputs"], dtype=np.float64)

        def commit(seconds: float) -> None:
            self._set_serialized_state(json.dumps(
                {"state": st.tolist(), "inputs": u.tolist(), "par": fp.tolist(), "initialized": True}).encode())

        files = tuple(sorted(Path(kernel.__file__).parent.glob("*.py")))
        return UnitKernel(f"{pkg}.kernel", st, fp, np.zeros(1, dtype=np.int64), u,
                          {p.name: p.index for p in interface.INPUTS}, {p.name: p.index for p in interface.OUTPUTS},
                          int(layout.N_OUTPUTS), files, commit=commit,
                          failure="the circuit's implicit solve did not converge even in smaller pieces (through "
                                  "FMI its doStep returns Discard)")

    def _serialized_state(self) -> bytes:
        """The instance's state through fmi2GetFMUstate + fmi2SerializeFMUstate."""
        state = self.save_state()
        try:
            size = ctypes.c_size_t()
            self._call("fmi2SerializedFMUstateSize", self._c, state, ctypes.byref(size))
            buf = (ctypes.c_char * size.value)()
            self._call("fmi2SerializeFMUstate", self._c, state, buf, size)
            return bytes(buf)
        finally:
            self.free_state(state)

    def _set_serialized_state(self, data: bytes) -> None:
        """fmi2DeSerializeFMUstate + fmi2SetFMUstate of bytes from :meth:`_serialized_state`."""
        state = ctypes.c_void_p()
        buf = (ctypes.c_char * len(data)).from_buffer_copy(data)
        self._call("fmi2DeSerializeFMUstate", self._c, buf, ctypes.c_size_t(len(data)), ctypes.byref(state))
        try:
            self.restore_state(state)
        finally:
            self.free_state(state)

    # --- state -------------------------------------------------------------------------
    def save_state(self) -> object:
        if not self.can_rollback:
            raise UnitError(f"{self.name}: the FMU does not declare canGetAndSetFMUstate", unit=self.name)
        state = ctypes.c_void_p()
        self._call("fmi3GetFMUState" if self.fmi3 else "fmi2GetFMUstate", self._c, ctypes.byref(state))
        return state

    def restore_state(self, s: object) -> None:
        self._call("fmi3SetFMUState" if self.fmi3 else "fmi2SetFMUstate", self._c, s)

    def free_state(self, s: object) -> None:
        if self._c is not None and s:
            self._call("fmi3FreeFMUState" if self.fmi3 else "fmi2FreeFMUstate", self._c, ctypes.byref(s))


def _intermediate_type():
    from fmpy.fmi3 import fmi3IntermediateUpdateCallback

    return fmi3IntermediateUpdateCallback

"""TrackedChassis: the in-plane tracked chassis behind the API of docs/architecture.md.

Band track: its multibody (hull x/z/pitch, six wheels) integrated in numba by
chassis.band_dynamics, the same scheme as PyBullet's (band_integrator="pybullet" runs it
on PyBullet instead: the reference, tests/chassis/test_band_dynamics.py); a do_step is
one compiled call. Chain track (shoes, hinges, sprocket, idler): the same way in numba by
chassis.chain_dynamics (its shoes in the plane, hinges solved exactly, stiff penalty
contacts); chain_integrator="pybullet" builds it in PyBullet (chassis.track_chain), the
reference it follows (tests/chassis/test_chain.py).

Frames: world x forward, z up; the hull centre of mass starts at x = 0 above flat road at
rest in static equilibrium. Outputs: `hull.z` is measured from that initial static
position; `hull.pitch` is nose-up positive (rad). Signs at the hydraulic interface:
`cylinder[i].displacement`/`.velocity` are compression positive (wheel up into the hull),
zero at the gas pre-charge volume; `cylinder[i].force` (input) is compression positive
(pushes wheel down and hull up); `tension.*` likewise, force positive tensions the track.
Cylinders 1..6 from the front. Units SI.

Inputs are held between steps and applied at every physics step (PyBullet clears joint
forces after each stepSimulation; the numba band applies them the same way). Accelerations (`hull.az`, `hull.pitch_acc`) are measured
as the velocity change the integrator made over the last do_step divided by its length:
PyBullet integrates semi-implicitly (v_{n+1} = v_n + h a_n), so dv/h is exactly the
acceleration it applied (forces, contacts and constraints), not a noisy derivative of
positions; over a multi-step do_step it is the mean of the per-step accelerations.
Drive (both tracks): the forward speed is held at `speed_m_per_s` by a velocity motor on
the hull's x joint (force limit drive_force_max_n); the traction it supplies is moved to
the track's ground side by a pitch moment (the band computes the traction exactly each
step, the chain takes the motor force of the previous step). The chain's sprocket turns
freely with the chain.
Input law (optional, set_force_law): over a do_step the seven force inputs may follow
f_i(t) = f_i + rate_i (t - t_start) + k_i (x_i(t) - x_ref_i) + c_i (v_i(t) - v_ref_i), with
x_i, v_i cylinder i's displacement/velocity (tension: the idler's), evaluated at every
physics step (mid-step time); the co-simulation master's linear-implicit coupling sets it
from the hydraulic model's interface Jacobian. applied_forces() gives the mean force
actually applied over the last do_step.
Start: the hull is placed at rest on flat road with every wheel at static_compression_m;
the inputs start at static_cylinder_forces() (which hold it there) and tension.force at
2 x track_pretension_n.
"""
from __future__ import annotations

import math
import operator
import os
import tempfile
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
import pybullet as pb

from chassis.band_dynamics import OUT, P_LENGTH0, P_Z0, W_OUT, W_U, BandDynamics, fill_outputs
from chassis.params import ChassisParameters
from chassis.road import Road
from chassis.track_band import BandGeometry, band_forces, convex_vertices
from chassis.urdf import JOINT_PITCH, JOINT_WHEEL0, JOINT_X, JOINT_Z, hull_urdf

if TYPE_CHECKING:
    from chassis.track_chain import ChainImpl, ChainNumba

__all__ = ["TrackedChassis", "Variable", "ChassisState", "ChassisKernel"]

_N_HULL_JOINTS = 9  # x, z, pitch, six wheels
# state vector layout: X, Z, pitch, vx, vz, w, q1..q6, qd1..qd6; joint order x, z, pitch, wheels
_ST_INDEX = np.array([0, 1, 2, 6, 7, 8, 9, 10, 11, 3, 4, 5, 12, 13, 14, 15, 16, 17])


@dataclass(frozen=True)
class Variable:
    """One chassis variable: name, causality ('input' | 'output'), unit, description."""

    name: str
    causality: Literal["input", "output"]
    unit: str
    description: str


def _variables() -> list[Variable]:
    v: list[Variable] = []
    for i in range(1, 7):
        v.append(Variable(f"cylinder[{i}].force", "input", "N", f"cylinder {i} force, compression positive (pushes wheel down, hull up)"))
    v.append(Variable("tension.force", "input", "N", "tension cylinder force, positive pushes the idler out (tensions the track)"))
    for i in range(1, 7):
        v.append(Variable(f"cylinder[{i}].displacement", "output", "m", f"cylinder {i} relative displacement, compression positive, 0 at gas pre-charge"))
        v.append(Variable(f"cylinder[{i}].velocity", "output", "m/s", f"cylinder {i} relative velocity, compression positive"))
    v += [
        Variable("tension.displacement", "output", "m", "idler displacement, compression (pushed in) positive, 0 at start"),
        Variable("tension.velocity", "output", "m/s", "idler velocity, compression positive"),
        Variable("hull.x", "output", "m", "hull centre of mass x (forward)"),
        Variable("hull.vx", "output", "m/s", "hull forward velocity"),
        Variable("hull.z", "output", "m", "hull centre of mass z from the initial static position"),
        Variable("hull.vz", "output", "m/s", "hull vertical velocity"),
        Variable("hull.az", "output", "m/s2", "hull vertical acceleration (integrator's dv/h over the last step)"),
        Variable("hull.pitch", "output", "rad", "hull pitch, nose up positive"),
        Variable("hull.pitch_rate", "output", "rad/s", "hull pitch rate"),
        Variable("hull.pitch_acc", "output", "rad/s2", "hull pitch acceleration (integrator's dw/h over the last step)"),
    ]
    for i in range(1, 7):
        v.append(Variable(f"wheel[{i}].contact_force", "output", "N", f"magnitude of the track/road force on wheel {i}"))
    v.append(Variable("track.tension", "output", "N", "track tension (chain: half the shoes' resultant on the idler; band: NaN)"))
    return v


_VARIABLES = _variables()
_INPUT_INDEX = {f"cylinder[{i}].force": i - 1 for i in range(1, 7)} | {"tension.force": 6}
_OUTPUT_NAMES = frozenset(v.name for v in _VARIABLES if v.causality == "output")
_OUT_INDEX = {n: k for k, n in enumerate(OUT)}
if [v.name for v in _VARIABLES if v.causality == "output"] != OUT:  # one order for both
    raise ImportError("chassis.band_dynamics.OUT does not list the chassis outputs in their order")


class ChassisKernel(NamedTuple):
    """TrackedChassis.kernel(): module (defines kstep / kout: chassis.band_kernel / chain_kernel), state (the work
    vector), fpar / ipar (constants), inputs (the force inputs, a view of the state), input and
    output slots by name, number of outputs."""

    module: str
    state: np.ndarray
    fpar: np.ndarray
    ipar: np.ndarray
    inputs: np.ndarray
    input_slots: dict
    output_slots: dict
    n_outputs: int


class ChassisState:
    """Saved chassis state, an opaque token for set_state; frees PyBullet's copy when dropped.

    PyBullet chain: every save and restore re-registers the colliders (to drop contact caches, see
    chassis.track_chain), which renames them inside PyBullet, so only the token saved or
    restored last can be restored (set_state re-saves it); older ones raise ValueError.
    """

    __slots__ = ("_sid", "python_state", "generation", "joints", "__weakref__")

    def __init__(self, sid: list[int] | None, python_state: tuple, generation: int,
                 joints: tuple | None = None) -> None:
        self._sid = sid
        self.python_state = python_state
        self.generation = generation
        self.joints = joints


class TrackedChassis:
    """In-plane tracked chassis (hull, six suspended wheels, band or chain track).

    params: ChassisParameters; road: Road; track: "band" (fast, no shoes) or "chain" (shoes
    on hinges). Both run in numba (chassis.band_dynamics, chassis.chain_dynamics) unless
    params.band_integrator / params.chain_integrator is "pybullet".
    """

    def __init__(self, *, params: ChassisParameters | None = None, road: Road | None = None,
                 track: Literal["band", "chain"] = "band") -> None:
        if track not in ("band", "chain"):
            raise ValueError(f"track={track!r}: valid values are 'band' and 'chain'")
        self.params = params if params is not None else ChassisParameters()
        self.road = road if road is not None else Road()
        self.track = track
        p = self.params
        self._h = p.physics_step_s
        self._closed = False
        self._steps = 0
        self._law: tuple | None = None  # (rate, k, c, x_ref, v_ref, t_start), arrays of 7
        self._acc = [0.0, 0.0]
        self._applied_sum = np.zeros(7)
        self._dyn: BandDynamics | None = None
        self._cid: int | None = None
        if track == "band" and p.band_integrator == "numba":
            self._impl: _BandNumba | _BandImpl | ChainImpl | ChainNumba = _BandNumba(self)
        elif track == "chain" and p.chain_integrator == "numba":
            from chassis.track_chain import ChainNumba  # the chain's modules: only a chain run imports them

            self._impl = ChainNumba(self)
        else:
            self._connect()
            self._st = np.zeros(18)
            self._u = np.zeros(7)
            self._applied = np.zeros(7)
            self._ctrl_joints = list(range(JOINT_Z, JOINT_WHEEL0 + 6))
            self._read_joints = list(range(_N_HULL_JOINTS))
            self._u[:] = [p.hull_mass_kg * p.gravity_m_per_s2 / 6.0] * 6 + [p.default_tension_force_n]
            if track == "band":
                self._impl = _BandImpl(self)
            else:
                from chassis.track_chain import ChainImpl  # the chain's modules: only a chain run imports them

                self._impl = ChainImpl(self)
            self._read()
        # the cylinder forces as a view of the inputs (cylinders 1..6, then tension)
        self._f_cyl = self._u[:6]
        self._z0 = self._st[1]
        self._static_forces = _static_cylinder_forces(self)
        self._u[:6] = self._static_forces
        self._applied[:] = self._u
        self._impl.started()
        self._getters = self._make_getters()

    def _connect(self) -> None:
        """A PyBullet world with the hull URDF (the chain, and the band's reference integrator)."""
        p = self.params
        self._cid = pb.connect(pb.DIRECT)
        cid = self._cid
        pb.setGravity(0, 0, -p.gravity_m_per_s2, physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=self._h, numSolverIterations=p.solver_iterations,
                                     numSubSteps=0, deterministicOverlappingPairs=1, erp=p.constraint_erp,
                                     contactBreakingThreshold=p.contact_breaking_threshold_m,
                                     physicsClientId=cid)
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="chassis_")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(hull_urdf(p, chain=(self.track == "chain")))
            self._body = pb.loadURDF(path, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                     physicsClientId=cid)
        finally:
            os.unlink(path)
        n_j = pb.getNumJoints(self._body, physicsClientId=cid)
        self._all_joints = list(range(n_j))
        for j in range(n_j):
            pb.setJointMotorControl2(self._body, j, pb.VELOCITY_CONTROL, force=0.0, physicsClientId=cid)
            pb.changeDynamics(self._body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                              physicsClientId=cid)
        pb.changeDynamics(self._body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)

    # ---------------------------------------------------------------- API
    def variables(self) -> list[Variable]:
        """All inputs and outputs (see docs/architecture.md, Chassis API)."""
        return list(_VARIABLES)

    def set_value(self, name: str, value: float) -> None:
        """Set an input: `cylinder[i].force` (N) for i = 1..6 or `tension.force` (N)."""
        idx = _INPUT_INDEX.get(name)
        if idx is None:
            raise KeyError(f"chassis input {name!r} does not exist; inputs are "
                           f"{sorted(_INPUT_INDEX)}")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"chassis input {name!r}: value {value!r} is not a finite number")
        self._u[idx] = v

    def get_value(self, name: str) -> float:
        """Read an output (or an input's held value) by name."""
        getter = self._getters.get(name)
        if getter is None:
            idx = _INPUT_INDEX.get(name)
            if idx is not None:
                return float(self._u[idx])
            raise KeyError(f"chassis variable {name!r} does not exist; see TrackedChassis.variables()")
        return float(getter())

    def output_reader(self, names: Sequence[str]) -> Callable[[], list[float]]:
        """A callable returning the current values of ``names`` (outputs or inputs' held
        values) as a new list: the bulk form of get_value for a caller reading the same
        names every step (band in numba: one array read and one C-level pick)."""
        names = list(names)
        for n in names:
            if n not in self._getters and n not in _INPUT_INDEX:
                raise KeyError(f"chassis variable {n!r} does not exist; see TrackedChassis.variables()")
        if not names:
            return lambda: []
        if self._dyn is not None:
            work = self._dyn.work
            idx = [W_U + _INPUT_INDEX[n] if n in _INPUT_INDEX else W_OUT + _OUT_INDEX[n] for n in names]
            if len(idx) == 1:
                k = idx[0]
                return lambda: [float(work[k])]
            lo, hi = min(idx), max(idx) + 1
            if idx == list(range(lo, hi)):  # a run of the work array: one slice read
                return lambda: work[lo:hi].tolist()
            pick = operator.itemgetter(*(k - lo for k in idx))
            return lambda: list(pick(work[lo:hi].tolist()))
        u = self._u
        fns = [self._getters[n] if n in self._getters else (lambda k=_INPUT_INDEX[n]: u[k]) for n in names]
        return lambda: [float(f()) for f in fns]

    def input_writer(self, names: Sequence[str]) -> Callable[[Sequence[float]], None]:
        """A callable setting the named inputs to a sequence of values in that order (the
        bulk form of set_value: same checks, one array write)."""
        names = list(names)
        for n in names:
            if n not in _INPUT_INDEX:
                raise KeyError(f"chassis input {n!r} does not exist; inputs are {sorted(_INPUT_INDEX)}")
        slots = [_INPUT_INDEX[n] for n in names]
        # a run of slots in order: a slice (writing through a fancy index costs twice as much)
        idx = slice(slots[0], slots[-1] + 1) if slots and slots == list(range(slots[0], slots[0] + len(slots))) \
            else np.array(slots, dtype=np.intp)
        u = self._u
        isfinite = math.isfinite

        def write(values: Sequence[float]) -> None:
            if not isfinite(sum(values)):  # one check; find the culprit only when it fails
                for n, v in zip(names, values):
                    if not isfinite(float(v)):
                        raise ValueError(f"chassis input {n!r}: value {v!r} is not a finite number")
            u[idx] = values

        return write

    def _make_getters(self) -> dict:
        if self._dyn is not None:
            out = self._dyn.out
            return {n: (lambda k=k: out[k]) for k, n in enumerate(OUT)}
        st = self._st
        impl = self._impl
        g: dict = {}
        for i in range(6):
            g[f"cylinder[{i + 1}].displacement"] = (lambda k=6 + i: st[k])
            g[f"cylinder[{i + 1}].velocity"] = (lambda k=12 + i: st[k])
            g[f"wheel[{i + 1}].contact_force"] = (lambda k=i: impl.wheel_contact_force(k))
        g.update({
            "hull.x": lambda: st[0], "hull.vx": lambda: st[3], "hull.z": lambda: st[1] - self._z0,
            "hull.vz": lambda: st[4], "hull.az": lambda: self._acc[0], "hull.pitch": lambda: st[2],
            "hull.pitch_rate": lambda: st[5], "hull.pitch_acc": lambda: self._acc[1],
            "tension.displacement": impl.tension_displacement, "tension.velocity": impl.tension_velocity,
            "track.tension": impl.track_tension,
        })
        return g

    def set_force_law(self, *, rate: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                      x_ref: np.ndarray, v_ref: np.ndarray, t_start: float) -> None:
        """Let the force inputs follow a linear law over the coming do_steps (see module doc).

        Arrays of 7 (cylinders 1..6, tension): rate (N/s), stiffness (N/m), damping (N.s/m),
        x_ref (m), v_ref (m/s) in the outputs' signs; t_start (s) the time rate counts from.
        """
        arrs = [np.array(a, dtype=float).reshape(7) for a in (rate, stiffness, damping, x_ref, v_ref)]
        if not all(np.all(np.isfinite(a)) for a in arrs) or not math.isfinite(t_start):
            raise ValueError("set_force_law: every coefficient and reference must be a finite number")
        self._law = (*arrs, float(t_start))
        if self._dyn is not None:
            self._dyn.law[:] = arrs

    def clear_force_law(self) -> None:
        """Back to inputs held over each do_step."""
        self._law = None

    def applied_forces(self) -> list[float]:
        """Mean force (N) applied over the last do_step: cylinders 1..6, then tension."""
        return self._applied.tolist()

    def _law_forces(self, t_mid: float) -> tuple[np.ndarray, float]:
        # the force is held over the physics step: evaluate the law at its middle (the
        # displacement advanced by half a step at the current velocity), else a stiff
        # displacement term lags by k v h / 2 (chassis.band_dynamics does the same in numba)
        rate, k, c, xr, vr, t0 = self._law
        st = self._st
        tau = t_mid - t0
        half = 0.5 * self._h
        v = st[12:18]
        f = self._f_cyl + rate[:6] * tau + k[:6] * (st[6:12] + half * v - xr[:6]) + c[:6] * (v - vr[:6])
        impl = self._impl
        vt = impl.tension_velocity()
        ft = (self._u[6] + rate[6] * tau + k[6] * (impl.tension_displacement() + half * vt - xr[6])
              + c[6] * (vt - vr[6]))
        return f, ft

    def do_step(self, t: float, h: float) -> None:
        """Advance from t to t + h (s) in physics steps of params.physics_step_s; h a multiple of it."""
        n = int(round(h / self._h))
        if n < 1 or abs(n * self._h - h) > 1e-9 * max(1.0, h):
            raise ValueError(f"do_step: h={h} s must be a positive multiple of physics_step_s={self._h} s")
        if self._dyn is not None:
            law = self._law
            self._dyn.step(n, self._h, t, law is not None, law[5] if law is not None else 0.0)
            self._steps += n
            return
        vz0 = self._st[4]
        w0 = self._st[5]
        step = self._impl.step
        if self._law is None:
            for _ in range(n):
                step(self._f_cyl, self._u[6])
            self._applied[:] = self._u
        else:
            acc = self._applied_sum
            acc[:] = 0.0
            hp = self._h
            for k in range(n):
                f, ft = self._law_forces(t + (k + 0.5) * hp)
                acc[:6] += f
                acc[6] += ft
                step(f, ft)
            self._applied[:] = acc / n
        self._steps += n
        self._acc[0] = (self._st[4] - vz0) / h
        self._acc[1] = (self._st[5] - w0) / h

    def static_cylinder_forces(self) -> list[float]:
        """Cylinder forces (N, compression positive) that hold the hull at rest where it starts.

        Each wheel carries its share of the hull weight and of what hangs on the hull (top
        run, idler, sprocket), plus the pull of the track tension at its wheel (band formula,
        T from the initial tension.force; the end wheels take ~T sin(run angle)). These are the default inputs: a run-in with
        a suspension that gives these forces at static_compression_m starts in equilibrium.
        """
        return list(self._static_forces)

    def wheel_centres_m(self) -> np.ndarray:
        """World (x, z) of the six wheel centres (m), front first."""
        if self._dyn is not None:
            p = self.params
            st = self._st
            c, s = math.cos(st[2]), math.sin(st[2])
            hx = np.array(p.wheel_x_m)
            hz = p.wheel_centre_z_m + st[6:12]
            return np.stack([st[0] + hx * c - hz * s, st[1] + hx * s + hz * c], axis=1)
        ls = pb.getLinkStates(self._body, list(range(JOINT_WHEEL0, JOINT_WHEEL0 + 6)), physicsClientId=self._cid)
        return np.array([[s[4][0], s[4][2]] for s in ls])

    def shoe_centres_m(self) -> np.ndarray:
        """World (x, z) of every shoe centre (m) in chain order; empty for the band."""
        if self.track != "chain":
            return np.zeros((0, 2))
        return self._impl.shoe_positions()

    def hinge_gaps_m(self) -> np.ndarray:
        """Chain closure: gap (m) at every constrained hinge; empty for the band."""
        if self.track != "chain":
            return np.zeros(0)
        return self._impl.hinge_gaps()

    def chain_forces(self) -> dict:
        """Chain track: forces of the last physics step (numba: its last sub-step), empty for the band.

        ``hinge_n`` (n x 2): the force (fx, fz; N) each hinge carries, hinge k joining shoe
        k's front end to shoe k+1's rear end (its magnitude is the chain tension there; None
        on PyBullet, which reports no forces of its rigid-body constraints);
        ``idler``, ``sprocket``: resultants (fx, fz; N) of the shoes' forces on them;
        ``road``: resultant of the road's forces on the shoes; ``sprocket_rate_rad_per_s``:
        the sprocket joint's rate (positive as the chain turns it when driving forward).
        """
        if self.track != "chain":
            return {}
        return self._impl.forces()

    @property
    def time_s(self) -> float:
        """Simulated time since construction: steps x physics_step_s (s)."""
        return self._steps * self._h

    def kernel(self) -> ChassisKernel | None:
        """The numba chassis as compiled functions on its own arrays (chassis.kernel), for a
        master that steps it from a compiled loop; None on PyBullet or under an input law.
        The arrays are the chassis' own (a step through them is a do_step); afterwards call
        ``advanced(seconds)`` so time_s counts the steps taken there."""
        if self._dyn is None or self._law is not None:
            return None
        from chassis.kernel import pack

        d = self._dyn
        ints = d.ipar if self.track == "band" else d.convex
        fp, ip = pack(d.par, d.road, ints, self._h)
        return ChassisKernel(f"chassis.{self.track}_kernel", d.work, fp, ip, d.work[W_U:W_U + 7], dict(_INPUT_INDEX),
                             dict(_OUT_INDEX), len(OUT))

    def advanced(self, seconds: float) -> None:
        """Count ``seconds`` (s, whole physics steps) stepped through :meth:`kernel`'s arrays."""
        self._steps += int(round(seconds / self._h))

    def get_state(self) -> ChassisState:
        """Save the whole state (PyBullet world + held inputs + measured accelerations).

        Band: the multibody holds no contacts (the band's are computed here), so its state
        is the joints' positions and velocities (numba: the whole work vector, a copy;
        PyBullet: 3 us, where pybullet.saveState costs ~700 us, more than ten physics
        steps); replay stays bit-exact (tests/chassis). The numba chain likewise (one vector:
        shoes, friction slots, hull). PyBullet chain: pybullet.saveState (contacts
        and solver caches)."""
        if self._dyn is not None:
            return ChassisState(None, (self._dyn.work.copy(), self._steps, self._law), 0)
        impl = self._impl.save()  # before saveState: the chain drops its contact caches here
        py = (self._st.copy(), self._u.copy(), list(self._acc), self._steps, impl, self._law,
              self._applied.copy())
        if self.track == "band":
            js = pb.getJointStates(self._body, self._all_joints, physicsClientId=self._cid)
            return ChassisState(None, py, self._impl.generation, tuple((j[0], j[1]) for j in js))
        sid = [pb.saveState(physicsClientId=self._cid)]
        token = ChassisState(sid, py, self._impl.generation)
        weakref.finalize(token, _remove_state, self._cid, sid)
        return token

    def set_state(self, token: ChassisState) -> None:
        """Restore a state saved by get_state (repeatedly; PyBullet chain: the latest token only)."""
        if token.generation != self._impl.generation:
            raise ValueError("chain chassis: only the state saved or restored last can be restored "
                             "(save a new one with get_state)")
        if self._dyn is not None:
            work, steps, law = token.python_state
            self._dyn.work[:] = work
            self._steps = steps
            self._law = law
            if law is not None:
                self._dyn.law[:] = law[:5]
            return
        if token._sid is None:
            for j, (q, qd) in zip(self._all_joints, token.joints):
                pb.resetJointState(self._body, j, q, qd, physicsClientId=self._cid)
        else:
            pb.restoreState(stateId=token._sid[0], physicsClientId=self._cid)
        st, inputs, acc, steps, impl, law, applied = token.python_state
        self._law = law
        self._applied[:] = applied
        self._st[:] = st
        self._u[:] = inputs
        self._acc = list(acc)
        self._steps = steps
        if self._impl.restore(impl):
            # the colliders were re-registered: re-save under their new names
            old = token._sid[0]
            token._sid[0] = pb.saveState(physicsClientId=self._cid)
            _remove_state(self._cid, [old])
            token.generation = self._impl.generation

    def close(self) -> None:
        """Disconnect from PyBullet (idempotent)."""
        if not self._closed:
            self._closed = True
            if self._cid is None:
                return
            try:
                pb.disconnect(physicsClientId=self._cid)
            except pb.error:
                pass

    def __enter__(self) -> "TrackedChassis":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---------------------------------------------------------------- helpers
    def _read(self) -> None:
        js = pb.getJointStates(self._body, self._read_joints, physicsClientId=self._cid)
        self._st[_ST_INDEX] = [j[0] for j in js[:_N_HULL_JOINTS]] + [j[1] for j in js[:_N_HULL_JOINTS]]

    def _reset_hull(self, *, z0: float, q0: float, vx: float) -> None:
        cid = self._cid
        pb.resetJointState(self._body, JOINT_X, 0.0, vx, physicsClientId=cid)
        pb.resetJointState(self._body, JOINT_Z, z0, 0.0, physicsClientId=cid)
        pb.resetJointState(self._body, JOINT_PITCH, 0.0, 0.0, physicsClientId=cid)
        for i in range(6):
            pb.resetJointState(self._body, JOINT_WHEEL0 + i, q0, 0.0, physicsClientId=cid)


def _static_cylinder_forces(ch: TrackedChassis) -> list[float]:
    p = ch.params
    geo = BandGeometry(p)
    q = np.zeros(9)
    wf = np.zeros(6)
    idl = np.zeros(2)
    no_road_x = np.array([-1e3, 1e3])
    no_road_z = np.array([-1e2, -1e2])
    band_forces(ch._st, np.zeros(6), p.band_tension_per_tension_force * ch._u[6], geo.top_weight,
                geo.hx, geo.hz0,
                geo.radius, geo.body, geo.lower_run, geo.ground_lever_z, no_road_x, no_road_z,
                np.zeros(2, dtype=np.int64), 0.0, 0.0, 0.0, q, wf, idl)
    share = (p.hull_mass_kg * p.gravity_m_per_s2 + geo.top_weight) / 6.0
    return [share + float(q[3 + i]) for i in range(6)]


def _remove_state(cid: int, sid: list[int]) -> None:
    try:
        pb.removeState(sid[0], physicsClientId=cid)
    except pb.error:
        pass


def _band_start(p: ChassisParameters, geo: BandGeometry) -> tuple[float, float]:
    """(hull z, wheel compression) of the band chassis at rest on flat road: every wheel at
    static_compression_m, each contact sagging under its share of the weight."""
    g = p.gravity_m_per_s2
    wheel_load = (p.hull_mass_kg * g + geo.top_weight) / 6.0 + p.wheel_assembly_mass_kg * g
    sag = wheel_load / p.band_contact_stiffness_n_per_m
    q0 = p.static_compression_m
    return -sag + geo.radius[0] - p.wheel_centre_z_m - q0, q0


class _BandNumba:
    """The band track with its multibody in numba (chassis.band_dynamics): the state and
    every input and output live in one work vector, a do_step is one compiled call."""

    generation = 0

    def __init__(self, ch: TrackedChassis) -> None:
        p = ch.params
        geo = BandGeometry(p)
        px, pz = ch.road.profile()
        dyn = BandDynamics(p, geo, px, pz, convex_vertices(px, pz))
        ch._dyn = dyn
        ch._st, ch._u, ch._applied = dyn.st, dyn.u, dyn.applied
        z0, q0 = _band_start(p, geo)
        dyn.st[[0, 1, 2, 3, 4, 5]] = (0.0, z0, 0.0, p.speed_m_per_s, 0.0, 0.0)
        dyn.st[6:12] = q0
        dyn.u[:] = [p.hull_mass_kg * p.gravity_m_per_s2 / 6.0] * 6 + [p.default_tension_force_n]
        band_forces(dyn.st, dyn.u[:6], p.band_tension_per_tension_force * max(dyn.u[6], 0.0), geo.top_weight,
                    geo.hx, geo.hz0, geo.radius, geo.body, geo.lower_run, geo.ground_lever_z, dyn.road[0],
                    dyn.road[1], dyn.ipar[2 * len(geo.hx):], p.band_contact_stiffness_n_per_m,
                    p.band_contact_damping_ns_per_m, p.band_span_damping_ns_per_m, dyn.q, dyn.wf, dyn.idl)
        dyn.set_references(z0, float(dyn.idl[0]))
        self.dyn = dyn

    def started(self) -> None:
        """The outputs before the first step (accelerations zero)."""
        d = self.dyn
        fill_outputs(d.st, d.par[P_Z0], d.par[P_LENGTH0], 0.0, 0.0, d.wf, d.idl, d.out)


class _BandImpl:
    """The band track on PyBullet's integrator (the reference for _BandNumba): penalty
    contacts and tension in numba, forces to PyBullet, one stepSimulation per physics step."""

    def __init__(self, ch: TrackedChassis) -> None:
        p = ch.params
        self.ch = ch
        self.geo = BandGeometry(p)
        px, pz = ch.road.profile()
        self.px = px
        self.pz = pz
        self.convex = convex_vertices(px, pz)
        self.q = np.zeros(9)
        self.wf = np.zeros(6)
        self.idl = np.zeros(2)
        z0, q0 = _band_start(p, self.geo)
        ch._reset_hull(z0=z0, q0=q0, vx=p.speed_m_per_s)
        pb.setJointMotorControl2(ch._body, JOINT_X, pb.VELOCITY_CONTROL, targetVelocity=p.speed_m_per_s,
                                 force=p.drive_force_max_n, physicsClientId=ch._cid)
        ch._read()
        self._forces()
        self.length0 = self.idl[0]
        self.k_c = p.band_contact_stiffness_n_per_m
        self.c_c = p.band_contact_damping_ns_per_m
        self.c_span = p.band_span_damping_ns_per_m
        self.t_per_f = p.band_tension_per_tension_force
        self._ctrl = ch._ctrl_joints
        self._torque = pb.TORQUE_CONTROL

    def started(self) -> None:
        pass

    def _forces(self) -> None:
        ch = self.ch
        p = ch.params
        g = self.geo
        band_forces(ch._st, ch._u[:6], p.band_tension_per_tension_force * max(ch._u[6], 0.0), g.top_weight,
                    g.hx, g.hz0, g.radius, g.body, g.lower_run, g.ground_lever_z, self.px, self.pz, self.convex,
                    p.band_contact_stiffness_n_per_m, p.band_contact_damping_ns_per_m, p.band_span_damping_ns_per_m,
                    self.q, self.wf, self.idl)

    def step(self, f_cyl: np.ndarray, f_tension: float) -> None:
        ch = self.ch
        g = self.geo
        band_forces(ch._st, f_cyl, self.t_per_f * max(f_tension, 0.0), g.top_weight,
                    g.hx, g.hz0, g.radius, g.body, g.lower_run, g.ground_lever_z, self.px, self.pz, self.convex,
                    self.k_c, self.c_c, self.c_span, self.q, self.wf, self.idl)
        pb.setJointMotorControlArray(ch._body, self._ctrl, self._torque, forces=self.q[1:].tolist(),
                                     physicsClientId=ch._cid)
        pb.stepSimulation(physicsClientId=ch._cid)
        ch._read()

    def wheel_contact_force(self, i: int) -> float:
        return self.wf[i]

    def tension_displacement(self) -> float:
        return 0.5 * (self.idl[0] - self.length0)

    def tension_velocity(self) -> float:
        return 0.5 * self.idl[1]

    def track_tension(self) -> float:
        return math.nan

    generation = 0

    def save(self) -> tuple:
        return (self.q.copy(), self.wf.copy(), self.idl.copy())

    def restore(self, s: tuple) -> bool:
        self.q[:] = s[0]
        self.wf[:] = s[1]
        self.idl[:] = s[2]
        return False

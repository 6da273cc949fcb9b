"""Adaptive communication step with rollback: long where the coupling is easy, short at contacts.

Why: with the hydraulic cylinders on the chassis' 20 kg wheels a step that holds the
force must stay below ~0.5 ms everywhere (cosim.algorithms.linear_implicit), although on
flat road nothing happens for seconds; the linear-implicit law carries the stiff, damped
part over long steps, and only where an end stop or a wheel's landing changes the force
faster than the law foresees must the step be short. Here the algorithm decides the step.

Time: the master's ``macro_step`` is the base tick; a step is a whole number m of ticks,
t = t0 + k * tick from the master's integer tick counter (cosim.master), never past the
limit h_max the master gives (the distance to the next event, output grid point or the
end). ``do_step`` returns the step it took.

One step [t, t + h]: every unit's state is saved, the step is tried with the ``coupling``
from the outputs at t, and a local error estimate eps (1 = at the tolerance) decides:
eps <= 1 accepts it (outputs published, the next step proposed by the controller);
eps > 1 rejects it: every unit is restored, h shrunk, the step tried again; at the
smallest step the result is accepted as is (counted in ``forced``).

coupling:
  ``linear-implicit`` (default): the receiver (the unit taking the force inputs, e.g.
  the chassis) steps under the providers' linearised law, then the providers on its new
  outputs (:meth:`LinearImplicit.trial`; probes every step, no halving of its own);
  ``gauss-seidel``: the receiver steps on its inputs held at their values at t, then the
  providers on its new outputs.
  Providers always step on fresh samples of the receiver (inputs at the step's end or,
  with linear extrapolation, interpolated between its start and end), so any step length
  is exact for them; the receiver's held inputs are the newest samples (constant
  extrapolation; gauss-seidel refuses the others).
law_rate (linear-implicit): the law's rate, the providers' own drift over the step,
  ``extrapolated`` (default) from their last two samples, so the misfit below measures
  what the law foresaw wrong (a rejected step is retried with a prediction); or
  ``predicted`` by a rolled-back provider step every step (the linear-implicit
  algorithm's way), which meets the providers' output at the step's end by construction:
  the misfit then sees only the in-step mismatch and underestimates the error.
error:
  ``misfit`` (default): the receiver's inputs against what the providers produced over
  the step, max over the inputs of |miss| / (tolerance |u| + abs_tolerance) (abs in the
  inputs' unit, N for forces): linear-implicit: the law's input at the step's end vs
  the providers' output there, and the mean input applied vs the trapezoidal mean of
  the providers' outputs; gauss-seidel: the held input vs the providers' output at the
  end (the constant hold against the linear one, an embedded lower-order estimate).
  ``energy``: the power ports' energy residual of the step (cosim.core.Core.port_residuals,
  ECCO: Sadjina et al. 2017, as libcosim's ecco_algorithm), RMS over the ports of
  |dE| / (abs_tolerance (J) + tolerance * E_step), E_step the energy the port carried.
controller (PI on eps, libcosim's ECCO form): after an accepted step the proposal p
  becomes p * clamp(safety * eps^-(i_gain + p_gain) * eps_prev^p_gain, min_change, max_change)
  (after a rejected one, the step taken times at most 1), within [min_step, max_step];
  a rejected step is retried at h * clamp(safety * eps^-i_gain, min_change, 0.5) (at least
  halved). The step taken is the longest of min_step * 2^j and max_step that is no
  longer than p nor than the master's limit: few distinct lengths, so the linear-implicit
  law keeps one Jacobian per length (re-probed after ``refresh_every`` uses or a
  rejection); growth therefore comes in doublings.
rollback: False never rejects (libcosim's ECCO: eps only sets the next step), so no unit
  needs to roll back with gauss-seidel (linear-implicit still probes its providers).
Sub-steps: with a variable step, ``core.substeps(u)`` counts sub-steps per ``max_step``
  (the scenario computes them so); a step h gives ceil(substeps * h / max_step).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from pydantic import Field

from cosim.algorithms.linear_implicit import LinearImplicit, step_on, substeps_for
from cosim.algorithms.stepping import Algorithm, AlgorithmSpec
from cosim.errors import BadInput, CapabilityError

if TYPE_CHECKING:
    from cosim.algorithms.compiled import CouplingPlan
    from cosim.core import Core
    from cosim.master import System

__all__ = ["Adaptive", "AdaptiveSpec"]

COUPLINGS = ("linear-implicit", "gauss-seidel")
ERRORS = ("misfit", "energy")


@dataclass
class Adaptive(Algorithm):
    """Variable communication step with rollback (module docstring).

    coupling: ``linear-implicit`` | ``gauss-seidel``; error: ``misfit`` | ``energy``;
    tolerance: relative (> 0); abs_tolerance: misfit: in the receiver inputs' unit (N),
    energy: J; min_step_s / max_step_s / initial_step_s: s (None: the tick / - / min);
    safety, min_change, max_change, i_gain, p_gain: the controller; rollback: reject
    steps above the tolerance; receiver: the unit whose inputs are watched (and take the
    law; None: the one unit accepting input laws); jacobian, perturbation: the
    linear-implicit law's (cosim.algorithms.linear_implicit).
    """

    coupling: str = "linear-implicit"
    error: str = "misfit"
    tolerance: float = 1e-3
    abs_tolerance: float = 10.0
    min_step_s: float | None = None
    max_step_s: float = 5e-3
    initial_step_s: float | None = None
    safety: float = 0.9
    min_change: float = 0.2
    max_change: float = 2.0
    i_gain: float = 0.3
    p_gain: float = 0.1
    rollback: bool = True
    receiver: str | None = None
    jacobian: str = "ports"
    perturbation: float = 1e-6
    law_rate: str = "extrapolated"
    refresh_every: int = 20
    name = "adaptive"
    variable_step = True
    spec: ClassVar[type[AlgorithmSpec]]
    steps: int = field(default=0, repr=False)
    rejected: int = field(default=0, repr=False)
    forced: int = field(default=0, repr=False)
    smallest_s: float = field(default=math.nan, repr=False)
    largest_s: float = field(default=math.nan, repr=False)
    _li: LinearImplicit | None = field(default=None, repr=False)
    _r: int = field(default=-1, repr=False)
    _tick: float = field(default=0.0, repr=False)
    _m: list = field(default_factory=lambda: [1, 1, 1.0], repr=False)  # min, max (ticks), next proposal
    _eps_prev: float = field(default=1.0, repr=False)
    _h_prev: float = field(default=0.0, repr=False)
    _allowed: list[int] = field(default_factory=lambda: [1], repr=False)
    _watch: list[tuple[int, int, int, float, float]] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        def bad(f: str, msg: str) -> BadInput:
            return BadInput(f"adaptive {f} {msg}", field=f"algorithm.{f}")

        if self.coupling not in COUPLINGS:
            raise bad("coupling", f"{self.coupling!r} must be one of {', '.join(COUPLINGS)}")
        if self.error not in ERRORS:
            raise bad("error", f"{self.error!r} must be one of {', '.join(ERRORS)}")
        if not (self.tolerance > 0 and self.abs_tolerance >= 0):
            raise bad("tolerance", f"{self.tolerance!r} must be > 0 (and abs_tolerance >= 0)")
        if not (self.max_step_s > 0 and math.isfinite(self.max_step_s)):
            raise bad("max_step_s", f"{self.max_step_s!r} must be a positive number of seconds")
        for f in ("min_step_s", "initial_step_s"):
            v = getattr(self, f)
            if v is not None and not (0 < v <= self.max_step_s):
                raise bad(f, f"{v!r} must be > 0 and at most max_step_s ({self.max_step_s!r} s)")
        if self.min_step_s is not None and self.initial_step_s is not None and self.initial_step_s < self.min_step_s:
            raise bad("initial_step_s", f"{self.initial_step_s!r} must be at least min_step_s ({self.min_step_s!r} s)")
        if not (0 < self.safety <= 1):
            raise bad("safety", f"{self.safety!r} must be in (0, 1]")
        if not (0 < self.min_change < 1 < self.max_change):
            raise bad("min_change", f"{self.min_change!r} and max_change {self.max_change!r} must satisfy "
                      "0 < min_change < 1 < max_change")
        if not (self.i_gain > 0 and self.p_gain >= 0):
            raise bad("i_gain", f"{self.i_gain!r} must be > 0 (and p_gain >= 0)")
        if not (isinstance(self.refresh_every, int) and self.refresh_every >= 1):
            raise bad("refresh_every", f"{self.refresh_every!r} must be an integer >= 1")
        if self.law_rate not in ("extrapolated", "predicted"):
            raise bad("law_rate", f"{self.law_rate!r} must be 'extrapolated' or 'predicted'")
        if self.coupling == "linear-implicit":
            self._li = LinearImplicit(receiver=self.receiver, jacobian=self.jacobian, perturbation=self.perturbation,
                                      max_refinements=0, refine_rel_tol=self.tolerance,
                                      refine_abs_tol=self.abs_tolerance)

    # ---------------------------------------------------------------- set-up
    def check_capabilities(self, system: "System") -> None:
        if self._li is not None:
            self._li.check_capabilities(system)
        if self.rollback:
            for u in system.units:
                if not getattr(u, "can_rollback", False):
                    raise CapabilityError(
                        f"algorithm 'adaptive' rolls every unit back when it rejects a step, but unit {u.name!r} "
                        "cannot save and restore its state (e.g. an FMU without canGetAndSetFMUstate); set "
                        "rollback: false (the error estimate then only sets the next step) or use a fixed step",
                        unit=u.name, capability="rollback")

    def check_macro_step(self, h: float) -> None:
        """The base tick h (s) must divide the min, max and initial steps."""
        for f, v in off_tick(self, h):
            raise BadInput(f"adaptive {f} = {v!r} s must be a whole multiple of the base tick (the master's "
                           f"macro step, {h!r} s)", field=f"algorithm.{f}")

    def bind(self, core: "Core") -> None:
        if core.order > (1 if self.coupling == "linear-implicit" else 0):
            raise BadInput(f"adaptive with {self.coupling} coupling needs extrapolation "
                           f"{'constant or linear' if self.coupling == 'linear-implicit' else 'constant'} (the held "
                           "inputs are the newest samples: their history is unevenly spaced)", field="extrapolation")
        if self._li is not None:
            self._li.bind(core)
            self._r = core.unit_names.index(self._li.receiver_name(core.units))
        else:
            self._r = core.unit_names.index(self._receiver_name(core))
        if self.error == "energy" and not core.ports:
            raise BadInput("adaptive error: energy needs power ports (a force connection into a unit paired with a "
                           "velocity connection out of it); measure them (Master(measure_energy=True) or an energy "
                           "correction) or use error: misfit", field="algorithm.error")
        # the receiver's real inputs and their sources: (slot, source unit, source output, gain, offset)
        self._watch = [(j, x.source, x.output, x.gain, x.offset) for j, x in enumerate(core.routes(self._r))
                       if x.real and x.source != self._r]
        if self.error == "misfit" and not self._watch:
            raise BadInput(f"adaptive: the receiver {core.unit_names[self._r]!r} has no connected real input to "
                           "watch; name another receiver", field="algorithm.receiver")
        self._r_in = core.input_names(self._r)
        self.steps = self.rejected = self.forced = 0
        self.smallest_s = self.largest_s = math.nan
        self._tick = 0.0
        self._eps_prev = 1.0
        self._h_prev = 0.0

    def _receiver_name(self, core: "Core") -> str:
        if self.receiver is not None:
            if self.receiver not in core.unit_names:
                raise BadInput(f"adaptive receiver {self.receiver!r} is not a unit; units: "
                               f"{', '.join(core.unit_names)}", field="algorithm.receiver")
            return self.receiver
        takers = [u.name for u in core.units if getattr(u, "accepts_input_law", False)]
        if len(takers) == 1:
            return takers[0]
        raise BadInput("adaptive: name the receiver (the unit whose inputs the error estimate watches); units that "
                       f"accept input laws: {', '.join(takers) or 'none'}", field="algorithm.receiver")

    def _ticks(self, core: "Core") -> None:
        tick = self._tick = core.tick_s
        self.check_macro_step(tick)
        lo = round(self.min_step_s / tick) if self.min_step_s is not None else 1
        hi = round(self.max_step_s / tick)
        first = round(self.initial_step_s / tick) if self.initial_step_s is not None else lo
        self._m = [lo, hi, float(first)]
        # few distinct lengths: the linear-implicit law keeps one Jacobian per length
        self._allowed = sorted({lo << j for j in range(64) if lo << j <= hi} | {hi})

    # ---------------------------------------------------------------- stepping
    def _pick(self, want: int, k_max: int) -> int:
        """The step in ticks: the longest allowed step (min_step times a power of two, or
        max_step) no longer than ``want`` and ending at or before the master's limit k_max
        ticks away (k_max itself if even min_step does not fit)."""
        best = 0
        for d in self._allowed:
            if d > want or d > k_max:
                break
            best = d
        return best or min(k_max, self._allowed[0])

    def do_step(self, core: "Core", n: int, t: float, h: float) -> float:
        if self._tick == 0.0:
            self._ticks(core)
        tick = self._tick
        lo, hi, nxt = self._m
        k_max = max(1, round(h / tick))
        m = self._pick(int(nxt + 1e-9), k_max)
        nu = core.n_units
        cur = [core.sample(u) for u in range(nu)]
        tokens = [core.save_state(u) for u in range(nu)] if self.rollback else None
        retry = False
        try:
            while True:
                hh = m * tick
                new, eps = self._trial(core, cur, t, hh, retry)
                if eps <= 1.0 or not self.rollback or m <= self._allowed[0]:
                    break
                for u in range(nu):
                    core.restore_state(u, tokens[u])
                self.rejected += 1
                retry = True
                f = min(0.5, max(self.min_change, self.safety * eps ** -self.i_gain))
                m = self._pick(max(1, int(m * f)), m - 1)
        finally:
            if tokens is not None:
                for u in range(nu):
                    core.free_state(u, tokens[u])
        if eps > 1.0 and self.rollback:
            self.forced += 1
        for u in range(nu):
            core.publish(u, new[u])
        core.end_macro_step(hh, refresh=False)  # the trial read every feedthrough unit at its end inputs
        self._propose(m, eps, lo, hi, rejected=retry)
        self.steps += 1
        self._h_prev = hh
        self.smallest_s = hh if not hh >= self.smallest_s else self.smallest_s
        self.largest_s = hh if not hh <= self.largest_s else self.largest_s
        return hh

    def compiled_plan(self, core: "Core") -> "CouplingPlan | None":
        """Gauss-seidel coupling with the misfit error runs compiled (cosim.algorithms.compiled)."""
        if self.coupling != "gauss-seidel" or self.error != "misfit" or core.n_units != 2:
            return None
        from cosim.algorithms.compiled import AdaptiveControl, CouplingPlan

        if self._tick == 0.0:
            self._ticks(core)
        lo, hi, nxt = self._m
        return CouplingPlan(first=self._r, adaptive=AdaptiveControl(
            tolerance=self.tolerance, abs_tolerance=self.abs_tolerance, allowed=list(self._allowed), lo=lo, hi=hi,
            proposal=nxt, eps_prev=self._eps_prev, safety=self.safety, min_change=self.min_change,
            max_change=self.max_change, i_gain=self.i_gain, p_gain=self.p_gain, rollback=self.rollback,
            reference_s=self.max_step_s))

    def adopt_compiled(self, counters: dict) -> None:
        self.steps += counters["steps"]
        self.rejected += counters["rejected"]
        self.forced += counters["forced"]
        for mine, theirs, keep in (("smallest_s", counters["smallest_s"], min), ("largest_s", counters["largest_s"], max)):
            old = getattr(self, mine)
            if theirs == theirs:  # not NaN: the loop took a step
                setattr(self, mine, theirs if old != old else keep(old, theirs))
        self._m[2] = counters["proposal"]
        self._eps_prev = counters["eps_prev"]
        if counters["steps"]:
            self._h_prev = counters["h_prev"]

    def _propose(self, m: int, eps: float, lo: int, hi: int, rejected: bool) -> None:
        """The next proposal (ticks, a real number) after a step of m ticks with estimate eps
        (PI controller, module docstring): the proposal, not the step taken, is scaled, so
        a step cut short by the master's limit or rounded down to a power of two does not
        shrink the next; after a rejection it is m times at most 1."""
        if eps <= 0.0 or not math.isfinite(eps):
            f = self.max_change if eps <= 0.0 else self.min_change
        else:
            f = self.safety * eps ** -(self.i_gain + self.p_gain) * max(self._eps_prev, 1e-10) ** self.p_gain
            f = min(self.max_change, max(self.min_change, f))
        self._eps_prev = max(eps, 1e-10) if math.isfinite(eps) else 1.0
        base = m * min(f, 1.0) if rejected else self._m[2] * f
        self._m[2] = max(float(lo), min(float(hi), base))

    def _trial(self, core: "Core", cur: list[list[Any]], t: float, hh: float,
               retry: bool) -> tuple[list[list[Any]], float]:
        """Step every unit over [t, t + hh] from outputs cur (retry: after a rejection, the law
        re-probed and predicted); (outputs at t + hh, error estimate eps)."""
        r = self._r
        if self._li is not None:
            self._li.prepare(self.max_step_s, self._h_prev or hh)
            refresh = retry or self._li.jacobian_uses(hh) >= self.refresh_every
            new, miss = self._li.trial(core, cur, t, hh, refresh=refresh,
                                       predict=retry or self.law_rate == "predicted", outputs_at_end=self._refresh)
            # what the receiver applied over the step (recorder, energy ports see it)
            core.record_inputs(r, core.units[r].applied_inputs(self._r_in))
            return new, (miss if self.error == "misfit" else self._energy_error(core, cur, new, hh))
        held = core.inputs_from(r, cur, correction=True)
        core.set_inputs(r, held)
        m = substeps_for(core, r, hh, self.max_step_s)
        hs = hh / m
        for q in range(m):
            core.step(r, t + q * hs, hs)
        new = list(cur)
        new[r] = core.read(r)
        for u in range(core.n_units):
            if u != r:
                step_on(core, u, cur, new, t, hh, substeps_for(core, u, hh, self.max_step_s))
                new[u] = core.read(u)
        self._refresh(core, new)
        if self.error != "misfit":
            return new, self._energy_error(core, cur, new, hh)
        worst = 0.0
        rel, ab = self.tolerance, self.abs_tolerance
        for j, s, i, g, o in self._watch:
            actual = g * new[s][i] + o
            scale = rel * max(abs(actual), abs(held[j])) + ab
            worst = max(worst, abs(actual - held[j]) / scale if scale > 0 else math.inf)
        return new, worst

    @staticmethod
    def _refresh(core: "Core", new: list[list[Any]]) -> None:
        """The feedthrough units' outputs at their inputs' end values, as the master's refresh
        would give them (skipped where the providers stepped on exactly those: constant
        extrapolation without a correction)."""
        corr = core.correction
        if core.has_feedthrough and (core.order > 0 or (corr is not None and corr.apply)):
            core.refresh_outputs(new)

    def _energy_error(self, core: "Core", cur: list[list[Any]], new: list[list[Any]], hh: float) -> float:
        """RMS over the ports of |residual| / (abs_tolerance + tolerance * energy carried)."""
        res = core.port_residuals(cur, new, hh)
        acc = 0.0
        for de, level in res:
            den = self.abs_tolerance + self.tolerance * level
            acc += (abs(de) / den) ** 2 if den > 0 else (0.0 if de == 0 else math.inf)
        return math.sqrt(acc / len(res))

    def describe(self) -> dict:
        d = {"name": self.name, "coupling": self.coupling, "error": self.error, "tolerance": self.tolerance,
             "abs_tolerance": self.abs_tolerance, "min_step_s": self.min_step_s, "max_step_s": self.max_step_s,
             "initial_step_s": self.initial_step_s, "rollback": self.rollback, "receiver": self.receiver,
             "law_rate": self.law_rate,
             "steps": self.steps, "rejected": self.rejected, "forced": self.forced,
             "smallest_step_s": self.smallest_s, "largest_step_s": self.largest_s}
        if self._li is not None:
            d["probes_total"] = self._li.probes_total
        return d


def off_tick(steps: Any, h: float) -> list[tuple[str, float]]:
    """(field, value) of each of min_step_s, max_step_s, initial_step_s (attributes of
    ``steps``, None = unset) that is not a whole multiple of the base tick h (s)."""
    out = []
    for f in ("min_step_s", "max_step_s", "initial_step_s"):
        v = getattr(steps, f)
        if v is not None and ((m := round(v / h)) < 1 or abs(m * h - v) > 1e-9 * v):
            out.append((f, v))
    return out


class AdaptiveSpec(AlgorithmSpec):
    """Variable communication step with rollback: each step tried, its local error estimated,
    rejected and retried shorter where it exceeds the tolerance (module docstring;
    ``master.macro_step_s`` is the base tick every step is a multiple of)."""

    type: Literal["adaptive"] = "adaptive"
    coupling: Literal["linear-implicit", "gauss-seidel"] = Field(
        Adaptive.coupling, description="how one step is taken: linear-implicit (the receiver under the providers' "
        "linearised law, probed every step) or gauss-seidel (the receiver on held inputs, then the providers)")
    error: Literal["misfit", "energy"] = Field(
        Adaptive.error, description="misfit: the receiver's inputs against what the providers produced over the "
        "step; energy: the power ports' energy residual of the step (ECCO)")
    tolerance: float = Field(Adaptive.tolerance, gt=0, description="relative tolerance of the error estimate")
    abs_tolerance: float = Field(Adaptive.abs_tolerance, ge=0, description="absolute part: misfit in the receiver "
                                 "inputs' unit (N for the chassis forces), energy in J")
    min_step_s: float | None = Field(None, gt=0, description="smallest step (s; a multiple of macro_step_s; "
                                     "default macro_step_s): at it a step is accepted whatever its error")
    max_step_s: float = Field(Adaptive.max_step_s, gt=0, description="largest step (s; a multiple of macro_step_s)")
    initial_step_s: float | None = Field(None, gt=0, description="first step (s; default min_step_s)")
    safety: float = Field(Adaptive.safety, gt=0, le=1, description="controller safety factor")
    min_change: float = Field(Adaptive.min_change, gt=0, lt=1, description="smallest step ratio per step")
    max_change: float = Field(Adaptive.max_change, gt=1, description="largest step ratio per step")
    i_gain: float = Field(Adaptive.i_gain, gt=0, description="PI controller: integral gain (exponent on eps)")
    p_gain: float = Field(Adaptive.p_gain, ge=0, description="PI controller: proportional gain (exponent on "
                          "eps_prev / eps)")
    rollback: bool = Field(Adaptive.rollback, description="reject steps above the tolerance (every unit restored); "
                           "false: the estimate only sets the next step (no unit needs to roll back)")
    receiver: str | None = Field(None, description="the unit whose inputs the misfit watches and that takes the "
                                 "linear-implicit law; default: the one unit that accepts input laws (the chassis)")
    jacobian: Literal["ports", "full"] = Field(Adaptive.jacobian, description="linear-implicit coupling: the law's "
                                               "Jacobian (see linear-implicit)")
    perturbation: float = Field(Adaptive.perturbation, gt=0, le=1e-2, description="linear-implicit coupling: probe "
                                "size relative to max(|y|, 1) in SI")
    law_rate: Literal["extrapolated", "predicted"] = Field(
        Adaptive.law_rate, description="linear-implicit coupling: the law's rate (the providers' own drift over the "
        "step) extrapolated from their last two samples, the Jacobian re-probed only when the step length changes "
        "(a rejected step is retried predicted and re-probed), or predicted every step by a rolled-back provider step")
    refresh_every: int = Field(Adaptive.refresh_every, ge=1, description="linear-implicit coupling: laws built "
                               "with one step length's Jacobian before it is probed again (and after a rejection)")

    variable_step: ClassVar[bool] = True

    def unit_problems(self, units: Sequence[str]) -> list[tuple[tuple[str, ...], str]]:
        if self.receiver is not None and self.receiver not in units:
            return [(("receiver",), f"unknown unit {self.receiver!r}; units: {', '.join(units)}")]
        return []

    def master_problems(self, macro_step_s: float, extrapolation: str) -> list[tuple[tuple[str, ...], str]]:
        out = [((f,), f"{v:g} s must be a whole multiple of master.macro_step_s ({macro_step_s:g} s, the base tick)")
               for f, v in off_tick(self, macro_step_s)]
        lo = self.min_step_s if self.min_step_s is not None else macro_step_s
        if lo > self.max_step_s:
            out.append((("max_step_s",), f"{self.max_step_s:g} s is below min_step_s ({lo:g} s)"))
        if self.initial_step_s is not None and not (lo <= self.initial_step_s <= self.max_step_s):
            out.append((("initial_step_s",), f"{self.initial_step_s:g} s must lie in [min_step_s, max_step_s] = "
                        f"[{lo:g}, {self.max_step_s:g}] s"))
        allowed = ("constant", "linear") if self.coupling == "linear-implicit" else ("constant",)
        if extrapolation not in allowed:
            out.append((("coupling",), f"{self.coupling} under a variable step needs master.extrapolation "
                        f"{' or '.join(allowed)} (got {extrapolation}): the held inputs' history is unevenly spaced"))
        return out

    def substep_reference_s(self, macro_step_s: float) -> float:
        return self.max_step_s

    def build(self, unit_order: Sequence[str]) -> Algorithm:
        return Adaptive(**self.model_dump(exclude={"type"}))


Adaptive.spec = AdaptiveSpec

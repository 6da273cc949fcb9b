"""Linear-implicit coupling: the receiver steps under a local linear model of its providers.

Why: the hydraulic cylinders act on the wheels as a stiff, strongly damped element (the
damping pipe gives ~5e4 N.s/m on a 20 kg wheel, the end stops 2e7 N/m). Any scheme that
holds the force over a macro step (jacobi, gauss-seidel, the fixed-point iteration, which
does not converge once h c / m > 1) is then limited to h ~ m / c ~ 0.5 ms. Here the unit
that receives the forces (the *receiver*, e.g. the chassis) is handed, for the coming
macro step [t_n, t_n + h], its inputs as a linear law of its own outputs y and of time,
evaluated at its internal steps (tau = (t - t_n) / h):

    u_j(t) = u_j(t_n) + (u_j^pred - u_j(t_n)) tau + sum_i J_ji (y_i(t) - y_i(t_n) - (y^_i - y_i(t_n)) tau)

y^ is the receiver's outputs at t_n + h predicted by linear extrapolation of its last two
samples; u^pred what the providers (the units driving the receiver) output after a step
of h on the inputs that prediction gives them (as their real step would form them, with
the master's extrapolation); J = d u / d y(t_n + h), by finite differences of that step
with the prediction perturbed (the providers are saved and restored around the probes,
so they must roll back; the receiver must accept input laws,
:class:`cosim.units.base.InputLaw`). Linearising about the predicted path, not about
inputs frozen at t_n, matters: a hydraulic FMU given a displacement that stops moving
sees its pipe flow stop, far from the operating point. Then each provider steps on the
receiver's fresh outputs, as in gauss-seidel.

Local error control: the law's input at the step's end is compared with the providers'
outputs there, and the mean input the receiver applied with the trapezoidal mean of the
providers' outputs; where either differs by more than refine_rel_tol |u| + refine_abs_tol
(an end stop reached inside the step, a friction regime change), every unit is rolled back
and the interval halved, up to max_refinements times (pieces are whole multiples of the
receiver's ``step_granule_s`` if it has one). Communication points stay t0 + n h.

jacobian: ``ports`` (default) pairs the receiver's inputs and outputs by port, the name up
to the last '.' (``cylinder[1].force`` with ``cylinder[1].displacement`` and
``.velocity``): one probe per output of a port, all ports perturbed at once (for the
hydraulic FMU 2 probes + 1 prediction per macro step); cross-port terms are left out.
``full``: one probe per receiver output that drives a provider, every term kept (the
receiver must accept them). perturbation: relative probe size, delta = perturbation *
max(|y|, 1) in the output's SI unit. refresh_every: macro steps between Jacobian
estimates (the prediction runs every step).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from pydantic import Field

from cosim.algorithms.stepping import Algorithm, AlgorithmSpec
from cosim.errors import BadInput, CapabilityError
from cosim.units.base import InputLaw

if TYPE_CHECKING:
    from cosim.core import Core
    from cosim.master import System

__all__ = ["LinearImplicit", "LinearImplicitSpec", "step_on", "substeps_for"]


def _port(name: str) -> str:
    return name.rpartition(".")[0]


def substeps_for(core: "Core", u: int, hh: float, reference_s: float) -> int:
    """Sub-steps of unit u over hh (s): core.substeps(u) per reference_s, never longer."""
    return max(1, math.ceil(core.substeps(u) * hh / reference_s - 1e-9))


def step_on(core: "Core", u: int, cur: Sequence[Sequence[Any]], new: Sequence[Sequence[Any]], t: float,
            hh: float, m: int) -> None:
    """Step unit u over [t, t + hh] in m equal sub-steps on its sources going from outputs
    ``cur`` (at t) to ``new`` (at t + hh, one list per unit): inputs at the end values
    (constant extrapolation) or, per sub-step, the mean of the straight line between them
    (otherwise; Integer and Boolean inputs at the end values). Energy correction included."""
    end = core.inputs_from(u, new, correction=True)
    hs = hh / m
    if core.order == 0:
        core.set_inputs(u, end)
        for k in range(m):
            core.step(u, t + k * hs, hs)
        return
    start = core.inputs_from(u, cur, correction=True)
    for k in range(m):
        w = (k + 0.5) / m
        core.set_inputs(u, [a + w * (b - a) if isinstance(a, float) else b for a, b in zip(start, end)])
        core.step(u, t + k * hs, hs)


@dataclass
class _Provider:
    """One provider unit's wiring to the receiver (unit index and slots, see cosim.core)."""

    unit: int
    # receiver outputs that drive this provider (indices into the receiver's outputs)
    outs: list[int]
    # receiver inputs driven by it: (receiver input slot, provider output index, gain)
    to_r: list[tuple[int, int, float]]
    # probes: receiver outputs perturbed together
    groups: list[list[int]]
    # (receiver input slot, probe) -> the receiver output its response is attributed to
    attribution: dict[tuple[int, int], int]


@dataclass
class LinearImplicit(Algorithm):
    """Receiver first under the providers' linearised response, then the providers.

    receiver: the unit that takes the law (None: the one unit that accepts input laws);
    jacobian: ``ports`` | ``full``; perturbation: relative probe size (> 0);
    refresh_every: macro steps between Jacobian estimates (>= 1).
    """

    receiver: str | None = None
    jacobian: str = "ports"
    perturbation: float = 1e-6
    refresh_every: int = 1
    max_refinements: int = 3
    refine_rel_tol: float = 0.05
    refine_abs_tol: float = 50.0  # in the receiver inputs' units (N for the chassis forces)
    name = "linear-implicit"
    probes_total: int = field(default=0, repr=False)
    refinements: int = field(default=0, repr=False)
    _g: dict = field(default_factory=dict, repr=False)
    _h: float = field(default=0.0, repr=False)
    _dt: float = field(default=0.0, repr=False)
    _r: int = field(default=-1, repr=False)
    _prov: list[_Provider] = field(default_factory=list, repr=False)
    _terms: list[tuple[int, int, int, float]] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        if self.jacobian not in ("ports", "full"):
            raise BadInput(f"linear-implicit jacobian {self.jacobian!r} must be 'ports' or 'full'",
                           field="algorithm.jacobian")
        if not (self.perturbation > 0):
            raise BadInput(f"linear-implicit perturbation {self.perturbation} must be > 0",
                           field="algorithm.perturbation")
        if not (isinstance(self.max_refinements, int) and 0 <= self.max_refinements <= 10):
            raise BadInput(f"linear-implicit max_refinements {self.max_refinements!r} must be an integer 0..10",
                           field="algorithm.max_refinements")
        if not (self.refine_rel_tol >= 0 and self.refine_abs_tol >= 0 and self.refine_rel_tol + self.refine_abs_tol > 0):
            raise BadInput("linear-implicit refine tolerances must be >= 0 and not both 0", field="algorithm.refine_rel_tol")
        if not (isinstance(self.refresh_every, int) and self.refresh_every >= 1):
            raise BadInput(f"linear-implicit refresh_every {self.refresh_every!r} must be an integer >= 1",
                           field="algorithm.refresh_every")

    # ---------------------------------------------------------------- set-up
    def receiver_name(self, units: Sequence[Any]) -> str:
        """The receiver's name among units (the one accepting input laws unless named)."""
        names = [u.name for u in units]
        if self.receiver is not None:
            if self.receiver not in names:
                raise BadInput(f"linear-implicit receiver {self.receiver!r} is not a unit; units: {', '.join(names)}",
                               field="algorithm.receiver")
            return self.receiver
        takers = [u.name for u in units if getattr(u, "accepts_input_law", False)]
        if len(takers) != 1:
            raise BadInput(
                "linear-implicit: name the receiver (the unit that takes the forces as a law); units that "
                f"accept input laws: {', '.join(takers) or 'none'}", field="algorithm.receiver")
        return takers[0]

    def check_capabilities(self, system: "System") -> None:
        rname = self.receiver_name(system.units)
        r = system.unit(rname)
        if not getattr(r, "accepts_input_law", False):
            raise CapabilityError(
                f"linear-implicit hands the receiver {rname!r} its inputs as a law of its outputs, but it does "
                "not accept input laws (the PyBullet chassis does); use gauss-seidel or name another receiver",
                unit=rname, capability="input law")
        drivers = {c.source_unit for c in system.connections if c.target_unit == rname}
        for u in system.units:
            if u.name in drivers and not getattr(u, "can_rollback", False):
                raise CapabilityError(
                    f"linear-implicit probes {u.name!r} (it drives {rname!r}) by stepping it with perturbed inputs "
                    "and rolling back, but it cannot save and restore its state (e.g. an FMU without "
                    "canGetAndSetFMUstate); use gauss-seidel",
                    unit=u.name, capability="rollback")

    def bind(self, core: "Core") -> None:
        r = self._r = core.unit_names.index(self.receiver_name(core.units))
        self.probes_total = self.refinements = 0
        self._g = {}
        self._prov = []
        r_in, r_out = core.input_names(r), core.output_names(r)
        for p in range(core.n_units):
            if p == r:
                continue
            outs = sorted({x.output for x in core.routes(p) if x.source == r and x.real})
            to_r = [(jr, x.output, x.gain) for jr, x in enumerate(core.routes(r)) if x.source == p and x.real]
            if not outs or not to_r:
                continue
            attribution: dict[tuple[int, int], int] = {}
            if self.jacobian == "full":
                groups = [[i] for i in outs]
                for jr, _, _ in to_r:
                    for gi, i in enumerate(outs):
                        attribution[(jr, gi)] = i
            else:
                by_port: dict[str, list[int]] = {}
                for i in outs:
                    by_port.setdefault(_port(r_out[i]), []).append(i)
                n_groups = max(len(v) for v in by_port.values())
                groups = [[os_[k] for os_ in by_port.values() if k < len(os_)] for k in range(n_groups)]
                for jr, _, _ in to_r:
                    for k, i in enumerate(by_port.get(_port(r_in[jr]), [])):
                        attribution[(jr, k)] = i
            self._prov.append(_Provider(p, outs, to_r, groups, attribution))
        if not self._prov:
            raise BadInput(f"linear-implicit: no unit both drives and is driven by the receiver "
                           f"{core.unit_names[r]!r}", field="algorithm.receiver")
        pairs = [(r_in[jr], r_out[i]) for pr in self._prov for (jr, _), i in pr.attribution.items()]
        problems = core.units[r].input_law_problems(sorted(set(pairs)))
        if problems:
            raise BadInput("linear-implicit: " + "; ".join(problems)
                           + (" (jacobian: ports keeps only same-port terms)" if self.jacobian == "full" else ""),
                           field="algorithm.jacobian")
        self._r_in, self._r_out = r_in, r_out
        self._jac: list[dict[tuple[int, int], float]] = [{} for _ in self._prov]  # the law's, this step
        # Jacobians by the step length they were probed over (s): [per provider], uses since
        self._jacs: dict[float, list] = {}

    # ---------------------------------------------------------------- stepping
    def _run(self, core: "Core", u: int, cur: list[list[Any]], y_end: list[Any], t: float, hh: float,
             depth: int) -> None:
        """Step unit u over [t, t + hh] with the receiver going from ``cur`` to ``y_end``, its
        inputs formed as the master forms them: over a whole macro step (depth 0) by
        core.advance (extrapolation, sub-steps), else by :func:`step_on` (as many sub-steps
        of the macro step's sub-step length, inputs at the end or interpolated)."""
        r = self._r
        if depth == 0:
            core.advance_assuming(u, t, hh, r, y_end)
            return
        new = list(cur)
        new[r] = y_end
        step_on(core, u, cur, new, t, hh, substeps_for(core, u, hh, self._h))

    def prepare(self, substep_reference_s: float, sample_spacing_s: float) -> None:
        """Before :meth:`trial` (a variable-step caller): the step the units' sub-step counts
        refer to (core.substeps(u) sub-steps per this many s) and the spacing of the
        receiver's last two samples (s; the prediction's slope)."""
        self._h = substep_reference_s
        self._dt = sample_spacing_s

    def trial(self, core: "Core", cur: list[list[Any]], t: float, hh: float, *,
              refresh: bool, predict: bool = True, outputs_at_end=None) -> tuple[list[list[Any]], float]:
        """One law step of every unit over [t, t + hh] from outputs ``cur`` (one list per unit),
        nothing split, published or rolled back: the receiver under the providers' linearised
        law, then each provider on the receiver's new outputs (sub-steps as :func:`step_on`).
        refresh: re-probe the Jacobian; predict: the law's rate from a rolled-back provider
        step (else extrapolated, :meth:`_law`). Returns the outputs at t + hh and the law's
        misfit (:meth:`_defect`: 1 = at refine_rel_tol |force| + refine_abs_tol). outputs_at_end:
        called with the new outputs after the providers stepped, before the misfit (e.g. to
        re-read feedthrough units at their end inputs)."""
        return self._attempt(core, cur, t, hh, 1, refresh, True, predict, outputs_at_end)

    def _attempt(self, core: "Core", cur: list[list[Any]], t: float, hh: float, depth: int,
                 refresh: bool, measure: bool, predict: bool = True,
                 outputs_at_end=None) -> tuple[list[list[Any]], float]:
        r = self._r
        law, parts = self._law(core, cur, t, hh, depth, refresh, predict)
        held = core.inputs_from(r, cur, correction=True)
        core.set_inputs(r, held)
        core.units[r].set_input_law(law)
        m = core.substeps(r) if depth == 0 else substeps_for(core, r, hh, self._h)
        hs = hh / m
        for q in range(m):
            core.step(r, t + q * hs, hs)
        new = list(cur)
        new[r] = core.read(r)
        for u in range(core.n_units):
            if u != r:
                self._run(core, u, cur, new[r], t, hh, depth)
                new[u] = core.read(u)
        if outputs_at_end is not None:
            outputs_at_end(core, new)
        return new, (self._defect(core, cur, new, held, parts, hh) if measure else 0.0)

    def _predict(self, core: "Core", cur: list[list[Any]], hh: float) -> list[Any]:
        """The receiver's outputs after hh (s), extrapolated linearly from its last two samples."""
        r = self._r
        y = list(cur[r])
        if core.n_samples(r) < 2:
            return y
        f = hh / self._dt
        return [a + f * (b - c) if isinstance(a, float) else a for a, b, c in zip(y, core.sample(r, 0), core.sample(r, 1))]

    def _probe(self, core: "Core", k: int, cur: list[list[Any]], y_hat: list[Any], t: float, h: float,
               depth: int, refresh: bool) -> list[Any]:
        """Prediction (and, if refresh, the Jacobian) of provider k over [t, t + h] on the
        receiver's predicted outputs y_hat; the provider is left where it was. Returns its
        predicted outputs."""
        pr = self._prov[k]
        p = pr.unit
        token = core.save_state(p)
        try:
            self._run(core, p, cur, y_hat, t, h, depth)
            pred = core.read(p)
            self.probes_total += 1
            if refresh:
                entry = self._jacs.setdefault(h, [[{} for _ in self._prov], 0])
                entry[1] = 0
                jac = self._jac[k] = entry[0][k]
                jac.clear()
                for gi, group in enumerate(pr.groups):
                    core.restore_state(p, token)
                    y = list(y_hat)
                    delta = {}
                    for i in group:
                        d = self.perturbation * max(abs(y[i]), 1.0)
                        y[i] += d
                        delta[i] = d
                    self._run(core, p, cur, y, t, h, depth)
                    out = core.read(p)
                    self.probes_total += 1
                    for jr, ip, gf in pr.to_r:
                        i = pr.attribution.get((jr, gi))
                        if i is not None:
                            jac[(jr, i)] = gf * (out[ip] - pred[ip]) / delta[i]
            core.restore_state(p, token)
        finally:
            core.free_state(p, token)
        return pred

    def _law(self, core: "Core", cur: list[list[Any]], t: float, h: float, depth: int, refresh: bool,
             predict: bool = True):
        """The receiver's law over [t, t + h] and, per receiver input slot, (rate, [(output, g)]).

        predict False: where the Jacobian is still valid, the providers' outputs at t + h are
        extrapolated linearly from their last two samples instead of predicted by a rolled-back
        step (no provider step: the law is then the linearly extrapolated input corrected by J
        for the receiver's departure from its own extrapolated path)."""
        r = self._r
        r_in, r_out = self._r_in, self._r_out
        y_r = cur[r]
        y_hat = self._predict(core, cur, h)
        terms, rates, parts = [], [], {}
        for k, pr in enumerate(self._prov):
            # a Jacobian is one of the step it was probed over (through the FMU's internal
            # dynamics it depends on the step length): re-probe for a different length
            entry = self._jacs.get(h)
            stale = refresh or entry is None or not entry[0][k]
            if not stale:
                self._jac[k] = entry[0][k]
            if predict or stale or core.n_samples(pr.unit) < 2:
                pred = self._probe(core, k, cur, y_hat, t, h, depth, stale)
            else:
                f = h / self._dt
                pred = [a + f * (a - b) if isinstance(a, float) else a for a, b in zip(cur[pr.unit],
                                                                                     core.sample(pr.unit, 1))]
            now = cur[pr.unit]
            for jr, ip, gf in pr.to_r:
                parts[jr] = [gf * (pred[ip] - now[ip]) / h, []]
            for (jr, i), g in self._jac[k].items():
                terms.append((r_in[jr], r_out[i], g, y_r[i]))
                parts[jr][0] -= g * (y_hat[i] - y_r[i]) / h
                parts[jr][1].append((i, g))
        rates = [(r_in[jr], v[0]) for jr, v in parts.items()]
        self._jacs[h][1] += 1
        return InputLaw(terms=tuple(terms), rates=tuple(rates), t_start_s=t), parts

    def jacobian_uses(self, h: float) -> int:
        """Laws built with the Jacobian of step h (s) since it was probed (-1: none probed)."""
        entry = self._jacs.get(h)
        return -1 if entry is None else entry[1]

    def _interval(self, core: "Core", t: float, g: float, j0: int, j1: int, cur: list[list[Any]],
                  depth: int, refresh: bool) -> list[list[Any]]:
        """Step every unit over [t + j0 g, t + j1 g] from outputs ``cur``; returns the outputs at
        the end. Splits the interval in two (rolling every unit back) while the law's force at
        the end misses the providers' by more than the tolerance."""
        nu = core.n_units
        ta, hh = t + j0 * g, (j1 - j0) * g
        split_ok = depth < self.max_refinements and j1 - j0 >= 2
        tokens = [core.save_state(u) for u in range(nu)] if split_ok else None
        try:
            new, miss = self._attempt(core, cur, ta, hh, depth, refresh or depth > 0, split_ok)
            if split_ok and miss > 1.0:
                for u in range(nu):
                    core.restore_state(u, tokens[u])
                self.refinements += 1
                jm = (j0 + j1) // 2
                mid = self._interval(core, t, g, j0, jm, cur, depth + 1, refresh)
                return self._interval(core, t, g, jm, j1, mid, depth + 1, refresh)
            return new
        finally:
            if tokens is not None:
                for u in range(nu):
                    core.free_state(u, tokens[u])

    def _defect(self, core: "Core", cur, new, held, parts, hh: float) -> float:
        """Largest miss of the law, relative to (rel |output| + abs): at the interval's end (law's
        input vs the providers' output there) and over it (the mean input the receiver applied
        vs the trapezoidal mean of the providers' outputs: an impulse the law gave or withheld,
        e.g. a linearised stop pulling before contact)."""
        worst = 0.0
        r = self._r
        applied = core.units[r].applied_inputs(self._r_in)
        rel, ab = self.refine_rel_tol, self.refine_abs_tol
        for k, pr in enumerate(self._prov):
            for jr, i, gf in pr.to_r:
                rate, terms = parts[jr]
                law_end = held[jr] + rate * hh + sum(c * (new[r][o] - cur[r][o]) for o, c in terms)
                actual = held[jr] + gf * (new[pr.unit][i] - cur[pr.unit][i])
                mean = held[jr] + 0.5 * gf * (new[pr.unit][i] - cur[pr.unit][i])
                scale = rel * max(abs(actual), abs(held[jr])) + ab
                worst = max(worst, abs(law_end - actual) / scale, abs(applied[jr] - mean) / scale)
        return worst

    def do_step(self, core: "Core", n: int, t: float, h: float) -> None:
        r = self._r
        refresh = n % self.refresh_every == 0 or not self._jacs
        cur = [core.sample(u) for u in range(core.n_units)]
        self._h = self._dt = h
        g = self._granule(core, h)
        new = self._interval(core, t, g, 0, int(round(h / g)), cur, 0, refresh)
        for u in range(core.n_units):
            core.publish(u, new[u])
        # what the receiver actually applied over its last interval (recorder and energy ports see it)
        core.record_inputs(r, core.units[r].applied_inputs(self._r_in))
        core.end_macro_step()

    def _granule(self, core: "Core", h: float) -> float:
        """Smallest piece a macro step may be split into: the receiver's own step if it has one."""
        g = self._g.get(h)
        if g is None:
            own = getattr(core.units[self._r], "step_granule_s", None)
            if own:
                m = int(round(h / own))
                g = h / m if m >= 1 and abs(m * own - h) <= 1e-9 * h else h
            else:
                g = h / (2 ** self.max_refinements)
            self._g[h] = g
        return g

    def describe(self) -> dict:
        return {"name": self.name, "receiver": self.receiver, "jacobian": self.jacobian,
                "perturbation": self.perturbation, "refresh_every": self.refresh_every,
                "max_refinements": self.max_refinements, "refine_rel_tol": self.refine_rel_tol,
                "refine_abs_tol": self.refine_abs_tol, "probes_total": self.probes_total,
                "refinements": self.refinements}


class LinearImplicitSpec(AlgorithmSpec):
    """The chassis steps under the hydraulics' linearised force response (interface Jacobian
    by finite differences of a rolled-back FMU step), then the hydraulics step on its new
    outputs (defaults: LinearImplicit's)."""

    type: Literal["linear-implicit"] = "linear-implicit"
    receiver: str | None = Field(None, description="the unit that takes the forces as a law; default: the one unit "
                                 "that accepts input laws (the PyBullet chassis)")
    jacobian: Literal["ports", "full"] = Field(
        LinearImplicit.jacobian, description="ports: each cylinder's force on its own displacement and velocity (2 "
        "probes per step); full: every cross term (one probe per input; the chassis accepts same-port terms only)")
    perturbation: float = Field(LinearImplicit.perturbation, gt=0, le=1e-2,
                                description="probe size relative to max(|y|, 1) in SI")
    refresh_every: int = Field(LinearImplicit.refresh_every, ge=1, description="macro steps between Jacobian estimates")
    max_refinements: int = Field(LinearImplicit.max_refinements, ge=0, le=10, description="times a macro step may be "
                                 "halved (all units rolled back) while the law misses the FMU's force (e.g. an end "
                                 "stop reached within the step); 0 = never")
    refine_rel_tol: float = Field(LinearImplicit.refine_rel_tol, ge=0, description="refine when the law's force at "
                                  "the step's end, or its mean over the step, misses the FMU's by more than "
                                  "refine_rel_tol * |force| + refine_abs_tol_n")
    refine_abs_tol_n: float = Field(LinearImplicit.refine_abs_tol, ge=0,
                                    description="absolute part of the refinement test (N)")

    def unit_problems(self, units: Sequence[str]) -> list[tuple[tuple[str, ...], str]]:
        if self.receiver is not None and self.receiver not in units:
            return [(("receiver",), f"unknown unit {self.receiver!r}; units: {', '.join(units)}")]
        return []

    def build(self, unit_order: Sequence[str]) -> Algorithm:
        return LinearImplicit(receiver=self.receiver, jacobian=self.jacobian, perturbation=self.perturbation,
                              refresh_every=self.refresh_every, max_refinements=self.max_refinements,
                              refine_rel_tol=self.refine_rel_tol, refine_abs_tol=self.refine_abs_tol_n)


LinearImplicit.spec = LinearImplicitSpec

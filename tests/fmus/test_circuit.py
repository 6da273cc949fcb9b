"""The circuit kernel against independent references: conservation, analytic equilibria,
the paper's incompressible pipe law, and a stiff ODE solver (scipy Radau) on the same
circuit written out here as pressure ODEs."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from fmus.params import CircuitParameters
from fmus.physics import components as C
from fmus.physics import layout as L
from fmus.physics.circuit import Circuit, CircuitStepError

P = CircuitParameters()
A1 = math.pi / 4 * P.bore_diameter**2
A2 = math.pi / 4 * (P.bore_diameter**2 - P.rod_diameter**2)


def _circuit(**overrides) -> Circuit:
    c = Circuit(P.model_copy(update=overrides).to_array())
    c.initialize()
    return c


def _set_cylinders(c: Circuit, x: float, v: float) -> None:
    for i in range(L.N_CYL):
        c.set_input(L.IN_X + i, x)
        c.set_input(L.IN_V + i, v)


def _set_mode(c: Circuit, valves: tuple, pump: int) -> None:
    """Valve commands A..D (1 open) and the pump command."""
    for iv, cmd in enumerate(valves):
        c.set_input(L.IN_VALVE + iv, cmd)
    c.set_input(L.IN_PUMP, pump)


def _out(c: Circuit, cyl: int, slot: int) -> float:
    return float(c.outputs()[cyl * L.OUT_CYL_STRIDE + slot])


def test_parameter_model_matches_kernel_layout():
    """Every kernel slot has exactly one pydantic field of the same name."""
    assert tuple(CircuitParameters.model_fields) == L.PARAMETER_NAMES


def test_static_force_is_gas_spring():
    """At rest the oil relaxes to tank pressure and the force is the polytropic gas force
    (p0 (V0/(V0 - A1 x))^n - p_atm) A1: the paper's static characteristic."""
    for x in (-0.03, 0.0, 0.02, 0.05):
        c = _circuit()
        _set_cylinders(c, x, 0.0)
        c.initialize()
        for _ in range(50):
            c.step(1e-3)
        v0 = A1 * P.gas_chamber_length
        gas = (P.gas_precharge_pressure * (v0 / (v0 - A1 * x)) ** P.gas_polytropic_index
               - P.ambient_pressure) * A1
        oil = (_out(c, 0, L.OC_P_OIL) - P.ambient_pressure) * A2
        assert _out(c, 0, L.OC_P_OIL) == pytest.approx(P.tank_pressure, abs=1.0)
        assert _out(c, 2, L.OC_FORCE) == pytest.approx(gas - oil, rel=1e-9)


def _orifice_q(dp, d):
    """Turbulent orifice with the laminar transition, written out independently."""
    g = P.valve_discharge_coefficient * math.pi / 4 * d**2 * math.sqrt(2 / P.oil_density)
    return g * dp / (dp * dp + P.orifice_transition_pressure**2) ** 0.25


def _paper_dp(q, d=P.pipe_diameter):
    """Paper 3.2.3 with the hard switch (flows here are far from Re = 2000)."""
    ac = math.pi / 4 * d**2
    vc = abs(q) / ac
    re = P.oil_density * vc * d / P.oil_viscosity
    lam = 80 / re if re < 2000 else 0.3164 * re**-0.25
    xi = P.pipe_loss_outflow if q > 0 else P.pipe_loss_inflow
    return math.copysign((xi + lam * P.pipe_length / d) * P.oil_density * vc**2 / 2, q)


@pytest.mark.parametrize("v", [0.05, -0.08, 0.3])
def test_constant_velocity_matches_incompressible_pipe_law(v):
    """Steady compression/extension at velocity v: each chamber draws A2 v through its
    pipe, all six through valve B. Chamber pressure = tank - valve drop - pipe drop, with
    both laws evaluated independently of the kernel (the paper's incompressible model)."""
    c = _circuit()
    x = 0.0
    h = 1e-3
    for n in range(300):
        x = v * n * h
        _set_cylinders(c, x, v)
        c.step(h)
    _set_cylinders(c, v * 300 * h, v)
    q_in = A2 * v  # into each chamber
    # line -> tank flow through valve B is -6 q_in; solve its pressure drop
    dp_b = brentq(lambda dp: _orifice_q(dp, P.valve_b_diameter) + 6 * q_in, -1e7, 1e7, xtol=1e-9)
    p_line = P.tank_pressure + dp_b
    p_oil = p_line + _paper_dp(-q_in)
    assert _out(c, 0, L.OC_FLOW) == pytest.approx(q_in, rel=2e-4)
    assert float(c.outputs()[L.OUT_LINE_PRESSURE]) == pytest.approx(p_line, abs=20.0)
    assert _out(c, 3, L.OC_P_OIL) == pytest.approx(max(p_oil, P.cavitation_pressure), abs=50.0)


def _radau_reference(t_end, amp, freq, d):
    """The road-mode circuit (chambers, line, accumulator A, valve B) as pressure ODEs,
    integrated by scipy's Radau at tight tolerance. All six cylinders move alike."""
    par = P.model_copy(update={"pipe_diameter": d})
    k, pref = par.oil_bulk_modulus, par.tank_pressure
    x_bot = -(par.stroke - par.gas_chamber_length)
    base = par.chamber_dead_volume + math.pi / 4 * d**2 * par.pipe_length
    w = 2 * math.pi * freq

    def vol(x):
        return base + A2 * (x - x_bot)

    def rhs(t, y):
        p, pl, sa = y
        x, v = amp * math.sin(w * t), amp * w * math.cos(w * t)
        q, _ = C.pipe_flow(p - pl, par.oil_density, par.oil_viscosity, d, par.pipe_length,
                           par.pipe_loss_outflow, par.pipe_loss_inflow, 2000.0, par.reynolds_blend)
        pa, _ = C.accumulator_pressure(sa, par.accumulator_dead_volume, par.accumulator_a_gas_volume,
                                       par.accumulator_a_precharge, par.gas_polytropic_index, k, pref,
                                       par.cavitation_pressure)
        qa = _orifice_q(pl - pa, par.accumulator_port_diameter)
        qb = _orifice_q(pl - pref, par.valve_b_diameter)
        dp = k / vol(x) * (-q - (1 + (p - pref) / k) * A2 * v)
        dpl = k / par.line_volume * (6 * q - qb - qa)
        return [dp, dpl, qa]

    sa0 = par.accumulator_dead_volume  # empty accumulator at tank pressure
    sol = solve_ivp(rhs, (0, t_end), [pref, pref, sa0], method="Radau", rtol=1e-10, atol=[1e-3, 1e-3, 1e-16],
                    dense_output=True, max_step=1e-3)
    assert sol.success
    return sol


def _run_sine(h, t_end, amp, freq, d):
    c = _circuit(pipe_diameter=d, max_internal_step=h)
    n_steps = int(round(t_end / h))
    w = 2 * math.pi * freq
    t = np.empty(n_steps)
    p = np.empty(n_steps)
    for n in range(n_steps):
        tn = n * h
        _set_cylinders(c, amp * math.sin(w * tn), amp * w * math.cos(w * tn))
        c.step(h)
        t[n] = (n + 1) * h
        p[n] = _out(c, 0, L.OC_P_OIL)
    return t, p


def test_chamber_pressure_converges_to_radau_reference():
    """Backward Euler converges to the stiff reference at first order as the step falls."""
    amp, freq, d, t_end = 0.012, 2.0, 6e-3, 0.5
    ref = _radau_reference(t_end, amp, freq, d)
    # the reference has no cavitation floor: keep the stroke gentle enough not to need one
    assert ref.y[0].min() > 2 * P.cavitation_pressure
    errors = []
    for h in (2e-3, 5e-4, 1.25e-4):
        t, p = _run_sine(h, t_end, amp, freq, d)
        mask = t > 0.1
        pr = ref.sol(t[mask])[0]
        errors.append(np.sqrt(np.mean((p[mask] - pr) ** 2)) / (pr.max() - pr.min()))
    assert errors[-1] < 0.01
    for coarse, fine in zip(errors, errors[1:]):
        assert coarse / fine > 2.5  # ~4x per step quartering at first order


def test_oil_is_conserved_through_mode_changes():
    """Total oil (all volumes + net tank exchange) is constant to solver tolerance through
    road -> lift -> hold wheels -> hold tension -> release, with moving cylinders."""
    c = _circuit()
    rng = np.random.default_rng(3)
    total0 = float(c.outputs()[L.OUT_OIL_TOTAL])
    modes = [(0, 1, 0, 0, 0), (1, 0, 1, 0, 1), (0, 0, 1, 0, 1), (0, 0, 0, 0, 1), (0, 1, 0, 1, 0)]
    h = 2e-3
    n = 0
    for mode in modes:
        _set_mode(c, mode[:4], mode[4])
        for _ in range(250):
            amp = rng.uniform(0.0, 0.03)
            _set_cylinders(c, amp * math.sin(3.0 * n * h), 3.0 * amp * math.cos(3.0 * n * h))
            c.set_input(L.IN_XT, 0.005 * math.sin(n * h))
            c.set_input(L.IN_VT, 0.005 * math.cos(n * h))
            c.step(h)
            n += 1
    total = float(c.outputs()[L.OUT_OIL_TOTAL])
    scale = A2 * P.stroke * 6
    assert abs(total - total0) < 1e-9 * scale


def test_lift_mode_is_capped_by_relief_valve():
    """Pump into blocked chambers (x held): pressure rises until the relief valve passes
    the whole pump flow, i.e. settles at p_tank + p_crack + Q_pump / gain."""
    c = _circuit()
    _set_mode(c, (1, 0, 1, 0), 1)
    for _ in range(4000):
        c.step(5e-3)
    expect = P.tank_pressure + P.relief_pressure + P.pump_flow / P.relief_gain
    assert float(c.outputs()[L.OUT_PUMP_PRESSURE]) == pytest.approx(expect, rel=0.02)
    assert float(c.outputs()[L.OUT_LINE_PRESSURE]) == pytest.approx(expect, rel=0.02)
    assert float(c.outputs()[L.OUT_ACC_A_PRESSURE]) == pytest.approx(expect, rel=0.02)


def test_hold_mode_keeps_wheels_on_accumulator():
    """With every valve shut the line and accumulator A form a closed gas spring:
    compressing the cylinders draws oil into their growing annuli, so the accumulator's
    gas expands and its pressure falls as its polytropic law says (independent: gas
    volume change = oil volume drawn)."""
    c = _circuit()
    _set_mode(c, (1, 0, 1, 0), 1)
    for _ in range(300):
        c.step(1e-2)
    _set_mode(c, (0, 0, 0, 0), 0)
    for _ in range(100):
        c.step(1e-2)
    p_before = float(c.outputs()[L.OUT_ACC_A_PRESSURE])
    # gas volume now, from the polytropic law
    vg0 = P.accumulator_a_gas_volume * (P.accumulator_a_precharge / p_before) ** (1 / P.gas_polytropic_index)
    dx, h, n = 0.01, 1e-2, 100
    for k in range(n):  # compress all six by 10 mm over 1 s: chambers take A2 dx each
        _set_cylinders(c, dx * k / n, dx / (n * h))
        c.step(h)
    _set_cylinders(c, dx, 0.0)
    for _ in range(200):
        c.step(1e-2)
    p_after = float(c.outputs()[L.OUT_ACC_A_PRESSURE])
    vg1 = vg0 + 6 * A2 * dx
    expect = P.accumulator_a_precharge * (P.accumulator_a_gas_volume / vg1) ** P.gas_polytropic_index
    # oil compressibility in line and chambers takes a little of the volume: 1 % band
    assert p_after == pytest.approx(expect, rel=0.01)
    assert p_after < p_before


def test_valve_opens_linearly_over_opening_time():
    c = _circuit(valve_opening_time=0.05)
    c.set_input(L.IN_VALVE + 0, 1)
    openings = []
    for _ in range(10):
        c.step(1e-2)
        openings.append(float(c.outputs()[L.OUT_VALVE_OPENING]))
    assert openings[:5] == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0], abs=1e-12)
    assert openings[5:] == [1.0] * 5


@pytest.mark.parametrize("h", [1e-4, 1e-3, 1e-2])
def test_any_macro_step_is_stable_with_cavitation(h):
    """A 1.5 mm pipe with a fast stroke cavitates on suction; at every macro step the
    solution stays finite and never below the cavitation pressure."""
    c = _circuit(pipe_diameter=1.5e-3)
    w = 2 * math.pi * 3.0
    n_steps = int(round(1.0 / h))
    pmin, fmax = np.inf, 0.0
    for n in range(n_steps):
        t = n * h
        _set_cylinders(c, 0.04 * math.sin(w * t), 0.04 * w * math.cos(w * t))
        c.step(h)
        pmin = min(pmin, _out(c, 0, L.OC_P_OIL))
        fmax = max(fmax, abs(_out(c, 0, L.OC_FORCE)))
    assert pmin == pytest.approx(P.cavitation_pressure)
    assert math.isfinite(fmax) and fmax < 1e6


def test_step_size_changes_little_in_quasi_static_regime():
    """Large and small macro steps agree once the chambers' time constants are far below
    both: backward Euler tends to the incompressible solution either way."""
    res = {}
    for h in (1e-4, 1e-2):
        c = _circuit()
        w = 2 * math.pi * 0.5
        n_steps = int(round(2.0 / h))
        for n in range(n_steps):
            t = n * h
            _set_cylinders(c, 0.04 * math.sin(w * t), 0.04 * w * math.cos(w * t))
            c.step(h)
        _set_cylinders(c, 0.04 * math.sin(w * 2.0), 0.04 * w * math.cos(w * 2.0))
        res[h] = _out(c, 0, L.OC_P_OIL)
    assert res[1e-2] == pytest.approx(res[1e-4], abs=300.0)


def test_restore_replays_bit_identically():
    c = _circuit()
    w = 2 * math.pi

    def run(n0, n1):
        out = []
        for n in range(n0, n1):
            _set_cylinders(c, 0.03 * math.sin(w * n * 1e-3), 0.03 * w * math.cos(w * n * 1e-3))
            c.step(1e-3)
            out.append(c.outputs().copy())
        return np.array(out)

    run(0, 200)
    saved = c.get_state()
    first = run(200, 400)
    c.set_state(saved)
    second = run(200, 400)
    assert np.array_equal(first, second)


def test_failed_solve_raises_with_step():
    c = _circuit(newton_tolerance=1e-300)  # unreachable tolerance: must fail cleanly
    _set_cylinders(c, 0.01, 0.5)
    with pytest.raises(CircuitStepError, match="step of 0.001"):
        c.step(1e-3)


def _gas_cycle(tau, amp, freq, cycles=3, h=1e-3):
    """Sine stroke with gas_heat_transfer on; returns (gas volumes, gas pressures) of the last cycle."""
    c = _circuit(gas_heat_transfer=True, gas_thermal_time_constant=tau)
    w = 2 * math.pi * freq
    n_cycle = int(round(1 / (freq * h)))
    vols, ps = [], []
    v0 = A1 * P.gas_chamber_length
    for n in range(cycles * n_cycle + 1):
        t = n * h
        x, v = amp * math.sin(w * t), amp * w * math.cos(w * t)
        _set_cylinders(c, x, v)
        c.step(h)
        _set_cylinders(c, amp * math.sin(w * (t + h)), amp * w * math.cos(w * (t + h)))
        if n >= (cycles - 1) * n_cycle:
            vols.append(v0 - A1 * amp * math.sin(w * (t + h)))
            ps.append(_out(c, 0, L.OC_P_GAS))
    return np.array(vols), np.array(ps)


@pytest.mark.parametrize("tau, law", [(1e6, "adiabatic"), (1e-6, "isothermal")])
def test_gas_heat_transfer_limits(tau, law):
    """Heat exchange extension: a very slow wall gives p V^gamma = const (adiabatic), a
    very fast one p V = const at the wall temperature (isothermal), from the pre-charge."""
    vols, ps = _gas_cycle(tau, 0.03, 1.0, cycles=1)
    v0 = A1 * P.gas_chamber_length
    expo = P.gas_heat_capacity_ratio if law == "adiabatic" else 1.0
    ref = P.gas_precharge_pressure * (v0 / vols) ** expo
    assert np.max(np.abs(ps - ref) / ref) < 1e-3


def test_gas_heat_transfer_dissipates_the_linear_theory_work():
    """Between the limits the p-V curve is a loop: the work done on the gas per cycle is
    pi dV^2 (p0/V0)(gamma-1) w tau / (1 + (w tau)^2) for small strokes (linearised energy
    balance, derived independently of the kernel)."""
    amp, freq, tau = 0.002, 0.5, 0.42
    vols, ps = _gas_cycle(tau, amp, freq, cycles=4)
    work = -np.sum(0.5 * (ps[1:] + ps[:-1]) * np.diff(vols))  # work done on the gas
    v0 = A1 * P.gas_chamber_length
    wt = 2 * math.pi * freq * tau
    g = P.gas_heat_capacity_ratio
    expect = math.pi * (A1 * amp) ** 2 * P.gas_precharge_pressure / v0 * (g - 1) * wt / (1 + wt**2)
    assert work > 0
    assert work == pytest.approx(expect, rel=0.05)


def _driven(c: Circuit, n: int, h: float, start=None) -> tuple[np.ndarray, np.ndarray]:
    """Step c through road -> lift (pump, relief) -> hold -> release with moving cylinders and
    tension cylinder; start(c) runs before every step (None: as shipped). Returns the oil
    pressure of cylinder 0, the line, tension and accumulator B pressures per step, and
    whether each step had to be split to converge."""
    modes = [(0, 1, 0, 0, 0), (1, 0, 1, 0, 1), (0, 0, 1, 0, 1), (0, 0, 0, 0, 1), (0, 1, 0, 1, 0)]
    out, split = [], []
    for k in range(n):
        if k % (n // len(modes)) == 0:
            mode = modes[k * len(modes) // n]
            _set_mode(c, mode[:4], mode[4])
        _set_cylinders(c, 0.02 * math.sin(4.0 * k * h), 0.08 * math.cos(4.0 * k * h))
        c.set_input(L.IN_XT, 0.004 * math.sin(2.0 * k * h))
        c.set_input(L.IN_VT, 0.008 * math.cos(2.0 * k * h))
        if start is not None:
            start(c)
        splits = c.state[L.ST_SPLITS]
        c.step(h)
        o = c.outputs()
        out.append([o[L.OC_P_OIL], o[L.OUT_LINE_PRESSURE], o[L.OUT_TENSION_PRESSURE], o[L.OUT_ACC_B_PRESSURE]])
        split.append(c.state[L.ST_SPLITS] > splits)
    return np.array(out), np.array(split)


def _start_from(value: float):
    def start(c: Circuit) -> None:
        c.state[L.ST_DSDT:L.ST_DSDT + L.N_NODES - L.N_CYL] = value
    return start


def test_predicted_start_reaches_the_same_solution_in_fewer_iterations():
    """Newton's start from the extrapolated oil amounts converges to the solution the start
    from the last state (the predictor zeroed before each step) converges to, within the
    solver's tolerance, through every mode; in fewer than half the iterations, and with no
    more steps split for want of convergence (a split step is a different integration, and
    its difference decays over the next steps: those are left out of the comparison)."""
    h = 5e-4
    shipped, plain = _circuit(), _circuit()
    a, split_a = _driven(shipped, 2000, h)
    b, split_b = _driven(plain, 2000, h, start=_start_from(0.0))
    assert split_a.sum() <= split_b.sum()
    assert shipped.state[L.ST_NEWTON] < 0.5 * plain.state[L.ST_NEWTON]
    near_split = np.convolve(split_a | split_b, np.ones(40), mode="full")[:len(a)] > 0
    assert near_split.mean() < 0.2  # most steps are compared
    # residual <= newton_tolerance x node volume: through dP/ds = K / V that is K x tol in
    # pressure (1.5e9 x 1e-11 = 0.015 Pa) per node; allow 20x for the nodes' coupling
    diff = np.abs(a - b)[~near_split]
    assert diff.max() < 20 * P.oil_bulk_modulus * P.newton_tolerance
    assert diff.max() > 0  # two different iterations, not the same code path


def test_failed_predicted_start_falls_back_to_the_last_state():
    """A predictor that cannot converge (NaN) costs nothing but time: the solve is done again
    from the last state, bit for bit what the start from there gives."""
    h = 5e-4
    bad, plain = _circuit(), _circuit()
    a, _ = _driven(bad, 600, h, start=_start_from(math.nan))
    b, _ = _driven(plain, 600, h, start=_start_from(0.0))
    assert np.array_equal(a, b)
    assert np.array_equal(bad.state[:L.ST_NEWTON], plain.state[:L.ST_NEWTON])

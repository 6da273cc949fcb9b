"""The half-vehicle hydropneumatic circuit (paper Fig. 4/10): kernels and a thin wrapper.

Topology (fixed here, numbers in ``layout``): six cylinders, each oil chamber joined by its
own damping pipe to a common line; valve A pump -> line, valve B line -> tank, valve C
pump -> tension node, valve D tension node -> tank; a relief valve pump -> tank;
accumulator A on the line and accumulator B on the tension node, each behind a port
orifice; the tension cylinder's chamber is the tension node. A pump (flow source from the
tank) feeds the pump node while commanded on.

Frames, signs, units: SI, pressures absolute. Cylinder displacement x and velocity v are
compression positive (x = 0 at the gas pre-charge volume); forces are compression
positive. The tension cylinder's displacement is compression positive (idler pushed in)
and its force pushes the idler outward. Branch flows are signed from the branch's first
node to its second (pipes: out of the chamber is positive).

Numerics: each node's unknown is its oil amount s (m3 at tank pressure, i.e. mass/rho);
its pressure is a monotone function P(s) (compressible oil with a cavitation floor, or an
accumulator's gas law). Backward Euler on ``s`` with every branch flow evaluated at the
new pressures is L-stable, conserves oil to the Newton tolerance (flows cancel pairwise)
and tends to the incompressible quasi-static solution when the macro step is far longer
than the chambers' time constants, so any macro step from 1e-4 to 1e-2 s is safe. The
six chambers are eliminated for a given line pressure (each a monotone scalar equation in
its pipe flow, solved by safeguarded Newton), so the coupled Newton has only the five
other nodes as unknowns; it starts from their last step's rates extrapolated (state
ST_DSDT), and from the old state should that fail. Gas: polytropic, or with gas_heat_transfer a temperature state
per cylinder updated exactly (adiabatic part, then relaxation to the wall). LuGre
bristles use their exact exponential update; valve openings move linearly over
``valve_opening_time``. Within a step the cylinders follow x(t) = x + v (t - t0) (the
first-order hold the displacement/velocity inputs define).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import components as C
from . import layout as L

__all__ = ["Circuit", "circuit_step", "circuit_outputs", "initial_state", "CircuitStepError"]


class CircuitStepError(RuntimeError):
    """The implicit solve did not converge even after step subdivision."""


@njit(cache=True)
def _areas(par):
    bore = par[L.P_BORE_DIAMETER]
    rod = par[L.P_ROD_DIAMETER]
    a1 = 0.25 * math.pi * bore * bore
    a2 = 0.25 * math.pi * (bore * bore - rod * rod)
    return a1, a2


@njit(cache=True)
def _chamber_volume(par, x):
    """Geometric oil volume of one chamber (m3) at displacement x, incl. its pipe's oil."""
    _, a2 = _areas(par)
    x_bot = -(par[L.P_STROKE] - par[L.P_GAS_CHAMBER_LENGTH])
    d = par[L.P_PIPE_DIAMETER]
    base = par[L.P_CHAMBER_DEAD_VOLUME] + 0.25 * math.pi * d * d * par[L.P_PIPE_LENGTH]
    vol = base + a2 * (x - x_bot)
    lim = 0.1 * base
    return vol if vol > lim else lim


@njit(cache=True)
def _tension_volume(par, xt):
    dt = par[L.P_TENSION_BORE_DIAMETER]
    at = 0.25 * math.pi * dt * dt
    v0 = par[L.P_TENSION_VOLUME]
    vol = v0 - at * xt
    lim = 0.05 * v0
    return vol if vol > lim else lim


@njit(cache=True)
def _node_pressure(k, s, par, xs):
    """Pressure (Pa abs) and dP/ds of node k holding oil amount s; xs: node positions."""
    bulk = par[L.P_OIL_BULK_MODULUS]
    pref = par[L.P_TANK_PRESSURE]
    pcav = par[L.P_CAVITATION_PRESSURE]
    if k < L.N_CYL:
        return C.liquid_pressure(s, _chamber_volume(par, xs[k]), bulk, pref, pcav)
    if k == L.NODE_LINE:
        return C.liquid_pressure(s, par[L.P_LINE_VOLUME], bulk, pref, pcav)
    if k == L.NODE_PUMP:
        return C.liquid_pressure(s, par[L.P_PUMP_VOLUME], bulk, pref, pcav)
    if k == L.NODE_TENSION:
        return C.liquid_pressure(s, _tension_volume(par, xs[L.N_CYL]), bulk, pref, pcav)
    n = par[L.P_GAS_POLYTROPIC_INDEX]
    dead = par[L.P_ACCUMULATOR_DEAD_VOLUME]
    if k == L.NODE_ACC_A:
        return C.accumulator_pressure(s, dead, par[L.P_ACCUMULATOR_A_GAS_VOLUME],
                                      par[L.P_ACCUMULATOR_A_PRECHARGE], n, bulk, pref, pcav)
    return C.accumulator_pressure(s, dead, par[L.P_ACCUMULATOR_B_GAS_VOLUME],
                                  par[L.P_ACCUMULATOR_B_PRECHARGE], n, bulk, pref, pcav)


@njit(cache=True)
def _node_scale(k, par, xs):
    """Volume scale (m3) of node k for the convergence test."""
    if k < L.N_CYL:
        return _chamber_volume(par, xs[k])
    if k == L.NODE_LINE:
        return par[L.P_LINE_VOLUME]
    if k == L.NODE_PUMP:
        return par[L.P_PUMP_VOLUME]
    if k == L.NODE_TENSION:
        return _tension_volume(par, xs[L.N_CYL])
    return par[L.P_ACCUMULATOR_DEAD_VOLUME]


@njit(cache=True)
def _branch_ends(b):
    """(first, second) node of a non-pipe branch b (pipes are eliminated per chamber)."""
    if b == L.BR_VALVE_A:
        return L.NODE_PUMP, L.NODE_LINE
    if b == L.BR_VALVE_B:
        return L.NODE_LINE, L.TANK
    if b == L.BR_VALVE_C:
        return L.NODE_PUMP, L.NODE_TENSION
    if b == L.BR_VALVE_D:
        return L.NODE_TENSION, L.TANK
    if b == L.BR_RELIEF:
        return L.NODE_PUMP, L.TANK
    if b == L.BR_ACC_A:
        return L.NODE_LINE, L.NODE_ACC_A
    return L.NODE_TENSION, L.NODE_ACC_B


@njit(cache=True)
def _branch_flow(b, dp, par, valve):
    """Flow (m3/s, first -> second node) and dq/d(dp) of a non-pipe branch b at drop dp."""
    rho = par[L.P_OIL_DENSITY]
    if b == L.BR_RELIEF:
        p_crack = par[L.P_RELIEF_PRESSURE]
        return C.relief_flow(dp, p_crack, par[L.P_RELIEF_GAIN], 0.01 * p_crack)
    cd = par[L.P_VALVE_DISCHARGE_COEFFICIENT]
    dpt = par[L.P_ORIFICE_TRANSITION_PRESSURE]
    if b == L.BR_ACC_A or b == L.BR_ACC_B:
        d = par[L.P_ACCUMULATOR_PORT_DIAMETER]
        return C.orifice_flow(dp, 0.25 * math.pi * d * d, cd, rho, dpt)
    iv = b - L.BR_VALVE_A
    d = par[L.P_VALVE_A_DIAMETER + iv]
    return C.orifice_flow(dp, valve[iv] * 0.25 * math.pi * d * d, cd, rho, dpt)


@njit(cache=True)
def _solve_dense(a, r, n):
    """Solve a x = r in place (Gaussian elimination, partial pivoting); r becomes x.

    Written out because numba's np.linalg needs scipy's LAPACK, which the FMU's runtime
    (numpy + numba only) does not have.
    """
    for col in range(n):
        piv = col
        big = abs(a[col, col])
        for row in range(col + 1, n):
            if abs(a[row, col]) > big:
                big = abs(a[row, col])
                piv = row
        if big == 0.0:
            return False
        if piv != col:
            for j in range(n):
                tmp = a[col, j]
                a[col, j] = a[piv, j]
                a[piv, j] = tmp
            tmp = r[col]
            r[col] = r[piv]
            r[piv] = tmp
        inv = 1.0 / a[col, col]
        for row in range(col + 1, n):
            f = a[row, col] * inv
            if f != 0.0:
                for j in range(col + 1, n):
                    a[row, j] -= f * a[col, j]
                r[row] -= f * r[col]
    for col in range(n - 1, -1, -1):
        acc = r[col]
        for j in range(col + 1, n):
            acc -= a[col, j] * r[j]
        r[col] = acc / a[col, col]
    return True


@njit(cache=True)
def _pipe_dp(q, par):
    return C.pipe_pressure_drop(q, par[L.P_OIL_DENSITY], par[L.P_OIL_VISCOSITY],
                                par[L.P_PIPE_DIAMETER], par[L.P_PIPE_LENGTH],
                                par[L.P_PIPE_LOSS_OUTFLOW], par[L.P_PIPE_LOSS_INFLOW],
                                par[L.P_REYNOLDS_CRITICAL], par[L.P_REYNOLDS_BLEND])


@njit(cache=True)
def _chamber_flow(p_line, s_old, h, par, vol, q_guess, tol):
    """Backward-Euler solve of one chamber for a given line pressure.

    Unknown: the pipe flow q (m3/s, out of the chamber). The chamber then holds
    s = s_old - h q at pressure p = p_line + dp(q). With S(p) = vol (1 + (p - pref)/K)
    the equation g(q) = S(p_line + dp(q)) - s_old + h q = 0 is monotone in q and needs
    no inversion of the pipe law (the stiff, curved part is solved here, by a safeguarded
    scalar Newton, not by the coupled Newton). Below the cavitation pressure the chamber
    holds p_cav with a cavity and q follows from the pipe law directly.
    Returns (q, s_new, dq/dp_line).
    """
    bulk = par[L.P_OIL_BULK_MODULUS]
    pref = par[L.P_TANK_PRESSURE]
    pcav = par[L.P_CAVITATION_PRESSURE]
    sp = vol / bulk  # dS/dp
    gtol = tol * vol
    # liquid branch first: g is monotone in q on the whole line, one root
    lo = -math.inf
    hi = math.inf
    q = q_guess
    dpdq = 1.0
    dp = 0.0
    for _ in range(80):
        dp, dpdq = _pipe_dp(q, par)
        g = vol * (1.0 + (p_line + dp - pref) / bulk) - s_old + h * q
        if abs(g) <= gtol:
            break
        if g > 0.0:
            hi = q
        else:
            lo = q
        new = q - g / (sp * dpdq + h)
        if not (lo < new < hi):
            if lo > -math.inf and hi < math.inf:
                new = 0.5 * (lo + hi)
            elif lo > -math.inf:
                new = lo + 2.0 * abs(q - lo) + 1e-9
            else:
                new = hi - 2.0 * abs(hi - q) - 1e-9
        q = new
    if p_line + dp >= pcav:
        return q, s_old - h * q, -sp / (sp * dpdq + h)
    # cavitating: the chamber sits at p_cav with a cavity; the pipe law alone sets q
    q_cav, g_cav = C.pipe_flow(pcav - p_line, par[L.P_OIL_DENSITY], par[L.P_OIL_VISCOSITY],
                               par[L.P_PIPE_DIAMETER], par[L.P_PIPE_LENGTH],
                               par[L.P_PIPE_LOSS_OUTFLOW], par[L.P_PIPE_LOSS_INFLOW],
                               par[L.P_REYNOLDS_CRITICAL], par[L.P_REYNOLDS_BLEND])
    return q_cav, s_old - h * q_cav, -g_cav


_N_OUTER = L.N_NODES - L.N_CYL  # line, pump, tension, accumulators: the coupled unknowns


@njit(cache=True)
def _outer_residual(s, s_old, h, par, xs, valve, pump_on, q, r, jac, want_jac):
    """Residual (m3) of the non-chamber nodes with every chamber eliminated for p_line.

    s, s_old: all node oil amounts (chambers are overwritten with their eliminated
    solution); q: branch flows (written); r, jac: outer residual and Jacobian d r/d s.
    """
    tol = par[L.P_NEWTON_TOLERANCE]
    p = np.empty(L.N_NODES)
    dpds = np.zeros(L.N_NODES)
    for k in range(L.N_CYL, L.N_NODES):
        p[k], dpds[k] = _node_pressure(k, s[k], par, xs)
        r[k - L.N_CYL] = s[k] - s_old[k]
    if want_jac:
        for i in range(_N_OUTER):
            for j in range(_N_OUTER):
                jac[i, j] = 0.0
            jac[i, i] = 1.0
    il = L.NODE_LINE - L.N_CYL
    for i in range(L.N_CYL):
        qi, si, dq = _chamber_flow(p[L.NODE_LINE], s_old[i], h, par,
                                   _chamber_volume(par, xs[i]), q[i], tol)
        q[i] = qi
        s[i] = si
        r[il] -= h * qi
        if want_jac:
            jac[il, il] -= h * dq * dpds[L.NODE_LINE]
    ptank = par[L.P_TANK_PRESSURE]
    for b in range(L.N_CYL, L.N_BRANCHES):
        a, c = _branch_ends(b)
        pc = p[c] if c >= 0 else ptank
        qb, g = _branch_flow(b, p[a] - pc, par, valve)
        q[b] = qb
        ia = a - L.N_CYL
        r[ia] += h * qb
        if c >= 0:
            r[c - L.N_CYL] -= h * qb
        if want_jac:
            jac[ia, ia] += h * g * dpds[a]
            if c >= 0:
                ic = c - L.N_CYL
                jac[ia, ic] -= h * g * dpds[c]
                jac[ic, ia] -= h * g * dpds[a]
                jac[ic, ic] += h * g * dpds[c]
    if pump_on:
        r[L.NODE_PUMP - L.N_CYL] -= h * par[L.P_PUMP_FLOW]


@njit(cache=True)
def _outer_norm(r, par, xs):
    worst = 0.0
    for i in range(_N_OUTER):
        e = abs(r[i]) / _node_scale(i + L.N_CYL, par, xs)
        if e > worst:
            worst = e
        elif e != e:  # NaN: never converged (a max that skipped it would read 0)
            return math.inf
    return worst


@njit(cache=True)
def _newton(s, s_old, h, par, xs, valve, pump_on, q):
    """Newton iterations on the non-chamber nodes from the s given, in place: (converged,
    iterations taken)."""
    tol = par[L.P_NEWTON_TOLERANCE]
    r = np.empty(_N_OUTER)
    jac = np.empty((_N_OUTER, _N_OUTER))
    trial = s.copy()
    r_trial = np.empty(_N_OUTER)
    jac_trial = np.empty((_N_OUTER, _N_OUTER))
    q_trial = q.copy()
    _outer_residual(s, s_old, h, par, xs, valve, pump_on, q, r, jac, True)
    norm = _outer_norm(r, par, xs)
    for it in range(60):
        if norm <= tol:
            return True, it
        dx = -r
        if not _solve_dense(jac, dx, _N_OUTER):
            return False, it
        lam = 1.0
        accepted = False
        for _ls in range(20):
            for k in range(_N_OUTER):
                trial[k + L.N_CYL] = s[k + L.N_CYL] + lam * dx[k]
            q_trial[:] = q
            # with its Jacobian: an accepted trial is the next iterate, whose residual and
            # Jacobian these are (evaluated again they would be the same numbers: every
            # chamber's solve starts converged there)
            _outer_residual(trial, s_old, h, par, xs, valve, pump_on, q_trial, r_trial, jac_trial, True)
            tnorm = _outer_norm(r_trial, par, xs)
            if tnorm < norm or tnorm <= tol:
                accepted = True
                break
            lam *= 0.5
        if not accepted:
            return False, it
        s[:] = trial
        q[:] = q_trial
        r[:] = r_trial
        jac[:, :] = jac_trial
        norm = tnorm
    return norm <= tol, 60


@njit(cache=True)
def _implicit_solve(s, h, par, xs, valve, pump_on, q, dsdt):
    """One backward-Euler step of all node oil amounts, in place: Newton iterations or -1.

    q holds the previous flows on entry (the chambers' warm start) and the new ones on exit.
    dsdt: the non-chamber nodes' oil rates of the last solve (m3/s), updated on success.
    Newton starts from the linear extrapolation s_old + h dsdt: from s_old it converged
    only linearly (7 iterations a step on the trapezoid, the tension node's stiff oil
    behind accumulator B's orifice), from the predictor in 2.6. Should that start fail,
    the solve is tried again from s_old, the start it always had (the count includes the
    failed start's iterations).
    """
    s_old = s.copy()
    q_old = q.copy()
    for k in range(_N_OUTER):
        s[k + L.N_CYL] = s_old[k + L.N_CYL] + h * dsdt[k]
    ok, iters = _newton(s, s_old, h, par, xs, valve, pump_on, q)
    if not ok:
        s[:] = s_old
        q[:] = q_old
        ok, again = _newton(s, s_old, h, par, xs, valve, pump_on, q)
        if not ok:
            return -1
        iters += again
    for k in range(_N_OUTER):
        dsdt[k] = (s[k + L.N_CYL] - s_old[k + L.N_CYL]) / h
    return iters


@njit(cache=True)
def _substep(state, par, inputs, tau0, hs):
    """Advance the state from tau0 to tau0 + hs after the step's start. True if converged."""
    s = state[L.ST_S:L.ST_S + L.N_NODES]
    q = state[L.ST_Q:L.ST_Q + L.N_BRANCHES]
    valve = state[L.ST_VALVE:L.ST_VALVE + 4]
    tau = tau0 + hs
    xs = np.empty(L.N_CYL + 1)
    for i in range(L.N_CYL):
        xs[i] = inputs[L.IN_X + i] + inputs[L.IN_V + i] * tau
    xs[L.N_CYL] = inputs[L.IN_XT] + inputs[L.IN_VT] * tau
    topen = par[L.P_VALVE_OPENING_TIME]
    for iv in range(4):
        target = 1.0 if inputs[L.IN_VALVE + iv] > 0.5 else 0.0
        if topen <= 0.0:
            valve[iv] = target
        elif valve[iv] < target:
            valve[iv] = min(target, valve[iv] + hs / topen)
        elif valve[iv] > target:
            valve[iv] = max(target, valve[iv] - hs / topen)
    pump_on = inputs[L.IN_PUMP] > 0.5
    iters = _implicit_solve(s, hs, par, xs, valve, pump_on, q, state[L.ST_DSDT:L.ST_DSDT + _N_OUTER])
    if iters < 0:
        return False
    state[L.ST_NEWTON] += iters
    if par[L.P_GAS_HEAT_TRANSFER] > 0.5:
        a1, _ = _areas(par)
        v0 = a1 * par[L.P_GAS_CHAMBER_LENGTH]
        vmin = 1e-3 * v0
        for i in range(L.N_CYL):
            state[L.ST_THETA + i] = C.gas_theta_update(
                state[L.ST_THETA + i], max(v0 - a1 * state[L.ST_XEND + i], vmin),
                max(v0 - a1 * xs[i], vmin), hs, par[L.P_GAS_HEAT_CAPACITY_RATIO],
                par[L.P_GAS_THERMAL_TIME_CONSTANT])
    for i in range(L.N_CYL + 1):
        state[L.ST_XEND + i] = xs[i]
    state[L.ST_TANK] += hs * (q[L.BR_VALVE_B] + q[L.BR_VALVE_D] + q[L.BR_RELIEF])
    if pump_on:
        state[L.ST_TANK] -= hs * par[L.P_PUMP_FLOW]
    for i in range(L.N_CYL):
        state[L.ST_Z + i] = C.lugre_z_update(
            state[L.ST_Z + i], inputs[L.IN_V + i], hs, par[L.P_LUGRE_SIGMA0],
            par[L.P_LUGRE_COULOMB_FORCE], par[L.P_LUGRE_STATIC_FORCE],
            par[L.P_LUGRE_STRIBECK_VELOCITY])
    return True


_MAX_SPLIT_LEVEL = 4  # a failing substep is retried in 4, 16, 64, 256 pieces


@njit(cache=True)
def _advance(state, par, inputs, h):
    """Advance the state by h with the inputs held (first-order hold on x). 0 = ok."""
    hmax = par[L.P_MAX_INTERNAL_STEP]
    nsub = int(math.ceil(h / hmax - 1e-9)) if hmax > 0.0 else 1
    if nsub < 1:
        nsub = 1
    hs = h / nsub
    for k in range(nsub):
        tau0 = k * hs  # from the substep counter, never accumulated
        saved = state.copy()
        ok = False
        for level in range(_MAX_SPLIT_LEVEL + 1):
            pieces = 4 ** level
            hp = hs / pieces
            ok = True
            for m in range(pieces):
                if not _substep(state, par, inputs, tau0 + m * hp, hp):
                    ok = False
                    break
            if ok:
                break
            state[:] = saved  # stiffness or a valve snapping shut: retry in smaller pieces
            state[L.ST_SPLITS] += 1.0
        if not ok:
            return 1
    return 0


@njit(cache=True)
def circuit_step(state, par, inputs, h):
    """Advance the circuit state (in place) over a macro step h (s) with inputs held.

    Returns 0 on success, 1 if the implicit solve failed even after subdivision (the
    state is then left at the last converged substep).
    """
    return _advance(state, par, inputs, h)


@njit(cache=True)
def total_oil(state):
    """Oil in all nodes plus the net amount returned to the tank (m3): conserved."""
    acc = state[L.ST_TANK]
    for k in range(L.N_NODES):
        acc += state[L.ST_S + k]
    return acc


@njit(cache=True)
def circuit_outputs(state, par, inputs, out):
    """Fill out[] (layout.OUT_*) from the state and the current inputs (direct feedthrough)."""
    a1, a2 = _areas(par)
    patm = par[L.P_AMBIENT_PRESSURE]
    length = par[L.P_GAS_CHAMBER_LENGTH]
    v0 = a1 * length
    x_top = length - par[L.P_TOP_STOP_GAS_LENGTH]
    x_bot = -(par[L.P_STROKE] - length)
    # Oil pressures belong to the geometry they were solved at, not to inputs set since:
    # a new displacement reaches the oil only through the next step's flows. Reading the
    # new x into a stiff chamber would show K A2 dx / V of spurious pressure.
    xs = state[L.ST_XEND:L.ST_XEND + L.N_CYL + 1]
    p = np.empty(L.N_NODES)
    for k in range(L.N_NODES):
        p[k], _ = _node_pressure(k, state[L.ST_S + k], par, xs)
    for i in range(L.N_CYL):
        x = inputs[L.IN_X + i]
        v = inputs[L.IN_V + i]
        if par[L.P_GAS_HEAT_TRANSFER] > 0.5:
            pg = C.gas_pressure_thermal(x, xs[i], state[L.ST_THETA + i],
                                        par[L.P_GAS_PRECHARGE_PRESSURE], v0, a1,
                                        par[L.P_GAS_HEAT_CAPACITY_RATIO], 1e-3 * v0)
        else:
            pg, _ = C.gas_pressure(x, par[L.P_GAS_PRECHARGE_PRESSURE], v0, a1,
                                   par[L.P_GAS_POLYTROPIC_INDEX], 1e-3 * v0)
        ff = C.lugre_force(state[L.ST_Z + i], v, par[L.P_LUGRE_SIGMA0], par[L.P_LUGRE_SIGMA1],
                           par[L.P_LUGRE_SIGMA2], par[L.P_LUGRE_COULOMB_FORCE],
                           par[L.P_LUGRE_STATIC_FORCE], par[L.P_LUGRE_STRIBECK_VELOCITY])
        fs, flag = C.end_stop_force(x, v, x_top, x_bot, par[L.P_END_STOP_STIFFNESS],
                                    par[L.P_END_STOP_DAMPING])
        po = p[i]
        base = i * L.OUT_CYL_STRIDE
        out[base + L.OC_FORCE] = (pg - patm) * a1 - (po - patm) * a2 + ff + fs
        out[base + L.OC_P_GAS] = pg
        out[base + L.OC_P_OIL] = po
        out[base + L.OC_FLOW] = -state[L.ST_Q + i]
        out[base + L.OC_FRICTION] = ff
        out[base + L.OC_STOP_FORCE] = fs
        out[base + L.OC_STOP] = flag
    dt = par[L.P_TENSION_BORE_DIAMETER]
    out[L.OUT_TENSION_FORCE] = (p[L.NODE_TENSION] - patm) * 0.25 * math.pi * dt * dt
    out[L.OUT_TENSION_PRESSURE] = p[L.NODE_TENSION]
    out[L.OUT_ACC_A_PRESSURE] = p[L.NODE_ACC_A]
    out[L.OUT_ACC_B_PRESSURE] = p[L.NODE_ACC_B]
    out[L.OUT_LINE_PRESSURE] = p[L.NODE_LINE]
    out[L.OUT_PUMP_PRESSURE] = p[L.NODE_PUMP]
    for iv in range(4):
        out[L.OUT_VALVE_OPENING + iv] = state[L.ST_VALVE + iv]
    out[L.OUT_OIL_TOTAL] = total_oil(state)


@njit(cache=True)
def _oil_for_pressure(k, p_target, par, xs):
    """Invert node k's pressure law: the oil amount s giving p_target (bisection)."""
    lo = 0.0
    hi = 4.0 * (_node_scale(k, par, xs) + par[L.P_ACCUMULATOR_A_GAS_VOLUME]
                + par[L.P_ACCUMULATOR_B_GAS_VOLUME])
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        pm, _ = _node_pressure(k, mid, par, xs)
        if pm < p_target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(cache=True)
def initial_state(par, inputs, state):
    """Fill state for a circuit at rest: chambers, line and pump at tank pressure, the
    tension node and accumulator B at the tension pre-load, accumulator A empty (tank
    pressure); LuGre bristles relaxed; valve openings equal to their commands."""
    xs = np.empty(L.N_CYL + 1)
    for i in range(L.N_CYL):
        xs[i] = inputs[L.IN_X + i]
    xs[L.N_CYL] = inputs[L.IN_XT]
    ptank = par[L.P_TANK_PRESSURE]
    for k in range(L.N_NODES):
        target = ptank
        if k == L.NODE_TENSION or k == L.NODE_ACC_B:
            target = par[L.P_TENSION_INITIAL_PRESSURE]
        state[L.ST_S + k] = _oil_for_pressure(k, target, par, xs)
    for i in range(L.N_CYL):
        state[L.ST_Z + i] = 0.0
        state[L.ST_THETA + i] = 1.0  # at rest the gas is at wall temperature
    for iv in range(4):
        state[L.ST_VALVE + iv] = 1.0 if inputs[L.IN_VALVE + iv] > 0.5 else 0.0
    state[L.ST_TANK] = 0.0
    for b in range(L.N_BRANCHES):
        state[L.ST_Q + b] = 0.0
    for k in range(_N_OUTER):
        state[L.ST_DSDT + k] = 0.0  # at rest: the first solve starts from the state itself
    for i in range(L.N_CYL + 1):
        state[L.ST_XEND + i] = xs[i]


class Circuit:
    """The circuit with its arrays: what the FMU slave, the tests and the rig model drive.

    par: parameter array in ``layout.PARAMETER_NAMES`` order (from
    ``fmus.params.CircuitParameters.to_array()``, or the FMU's parameter variables).
    """

    def __init__(self, par: np.ndarray) -> None:
        self.par = np.ascontiguousarray(par, dtype=np.float64)
        if self.par.shape != (L.N_PARAMS,):
            raise ValueError(f"expected {L.N_PARAMS} parameters, got {self.par.shape}")
        self.inputs = np.zeros(L.N_INPUTS)
        self.inputs[L.IN_VALVE + 1] = 1.0  # road mode: valve B open
        self.state = np.zeros(L.N_STATE)
        self.out = np.zeros(L.N_OUTPUTS)
        self._dirty = True

    def initialize(self) -> None:
        """Put the circuit at rest for the current inputs (call after setting them)."""
        initial_state(self.par, self.inputs, self.state)
        self._dirty = True

    def step(self, h: float) -> None:
        """Advance by h seconds with the current inputs; raises CircuitStepError on failure."""
        status = circuit_step(self.state, self.par, self.inputs, h)
        self._dirty = True
        if status != 0:
            raise CircuitStepError(f"implicit solve failed over a step of {h:g} s")

    def set_input(self, index: int, value: float) -> None:
        """Set one input slot (layout.IN_*)."""
        self.inputs[index] = value
        self._dirty = True

    def outputs(self) -> np.ndarray:
        """Current outputs (layout.OUT_*), recomputed only when inputs or state changed."""
        if self._dirty:
            circuit_outputs(self.state, self.par, self.inputs, self.out)
            self._dirty = False
        return self.out

    def get_state(self) -> np.ndarray:
        """A copy of the full internal state (bit-exact restore)."""
        return self.state.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from get_state()."""
        self.state[:] = state
        self._dirty = True

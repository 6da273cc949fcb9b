"""Index layout of the flat arrays the circuit kernels work on.

The kernels take float64 arrays (numba-friendly); these constants name their slots.
The parameter order here is the contract with ``fmus.params.CircuitParameters``, whose
field names must be exactly ``PARAMETER_NAMES`` (a test checks it); defaults and units
live only there.
"""
from __future__ import annotations

N_CYL = 6

# --- parameters -----------------------------------------------------------------
P_BORE_DIAMETER = 0
P_ROD_DIAMETER = 1
P_STROKE = 2
P_GAS_CHAMBER_LENGTH = 3
P_GAS_PRECHARGE_PRESSURE = 4
P_GAS_POLYTROPIC_INDEX = 5
P_TOP_STOP_GAS_LENGTH = 6
P_END_STOP_STIFFNESS = 7
P_END_STOP_DAMPING = 8
P_CHAMBER_DEAD_VOLUME = 9
P_OIL_DENSITY = 10
P_OIL_VISCOSITY = 11
P_OIL_BULK_MODULUS = 12
P_CAVITATION_PRESSURE = 13
P_AMBIENT_PRESSURE = 14
P_TANK_PRESSURE = 15
P_PIPE_DIAMETER = 16
P_PIPE_LENGTH = 17
P_PIPE_LOSS_OUTFLOW = 18
P_PIPE_LOSS_INFLOW = 19
P_REYNOLDS_CRITICAL = 20
P_REYNOLDS_BLEND = 21
P_LUGRE_SIGMA0 = 22
P_LUGRE_SIGMA1 = 23
P_LUGRE_SIGMA2 = 24
P_LUGRE_STATIC_FORCE = 25
P_LUGRE_COULOMB_FORCE = 26
P_LUGRE_STRIBECK_VELOCITY = 27
P_LINE_VOLUME = 28
P_VALVE_A_DIAMETER = 29
P_VALVE_B_DIAMETER = 30
P_VALVE_C_DIAMETER = 31
P_VALVE_D_DIAMETER = 32
P_VALVE_DISCHARGE_COEFFICIENT = 33
P_VALVE_OPENING_TIME = 34
P_ORIFICE_TRANSITION_PRESSURE = 35
P_PUMP_FLOW = 36
P_PUMP_VOLUME = 37
P_RELIEF_PRESSURE = 38
P_RELIEF_GAIN = 39
P_ACCUMULATOR_A_GAS_VOLUME = 40
P_ACCUMULATOR_A_PRECHARGE = 41
P_ACCUMULATOR_B_GAS_VOLUME = 42
P_ACCUMULATOR_B_PRECHARGE = 43
P_ACCUMULATOR_DEAD_VOLUME = 44
P_ACCUMULATOR_PORT_DIAMETER = 45
P_TENSION_BORE_DIAMETER = 46
P_TENSION_VOLUME = 47
P_TENSION_INITIAL_PRESSURE = 48
P_MAX_INTERNAL_STEP = 49
P_NEWTON_TOLERANCE = 50
P_GAS_HEAT_TRANSFER = 51
P_GAS_THERMAL_TIME_CONSTANT = 52
P_GAS_HEAT_CAPACITY_RATIO = 53

PARAMETER_NAMES = tuple(
    name[2:].lower() for name, value in sorted(
        ((k, v) for k, v in dict(globals()).items() if k.startswith("P_")), key=lambda kv: kv[1]
    )
)
N_PARAMS = len(PARAMETER_NAMES)

# --- inputs ---------------------------------------------------------------------
IN_X = 0            # cylinder displacements, N_CYL slots (m, compression positive)
IN_V = N_CYL        # cylinder velocities, N_CYL slots (m/s)
IN_XT = 2 * N_CYL   # tension cylinder displacement (m, compression positive)
IN_VT = IN_XT + 1   # tension cylinder velocity (m/s)
IN_VALVE = IN_VT + 1  # valve commands A..D, 4 slots (1 open, 0 closed)
IN_PUMP = IN_VALVE + 4  # pump command (1 on, 0 off)
N_INPUTS = IN_PUMP + 1

# --- nodes (pressure volumes; their oil amounts are the implicit unknowns) ---------
NODE_LINE = N_CYL       # chambers are nodes 0..N_CYL-1
NODE_PUMP = N_CYL + 1
NODE_TENSION = N_CYL + 2
NODE_ACC_A = N_CYL + 3
NODE_ACC_B = N_CYL + 4
N_NODES = N_CYL + 5
TANK = -1               # boundary at tank pressure, not an unknown

# --- branches (flow paths between nodes) -------------------------------------------
BR_VALVE_A = N_CYL      # pipes are branches 0..N_CYL-1 (chamber -> line)
BR_VALVE_B = N_CYL + 1
BR_VALVE_C = N_CYL + 2
BR_VALVE_D = N_CYL + 3
BR_RELIEF = N_CYL + 4
BR_ACC_A = N_CYL + 5
BR_ACC_B = N_CYL + 6
N_BRANCHES = N_CYL + 7

# --- state ------------------------------------------------------------------------
ST_S = 0                        # oil amount per node (m3 at tank pressure), N_NODES slots
ST_Z = N_NODES                  # LuGre bristle deflection per cylinder (m)
ST_VALVE = ST_Z + N_CYL         # valve openings A..D (0..1)
ST_TANK = ST_VALVE + 4          # net oil volume returned to the tank since start (m3)
ST_Q = ST_TANK + 1              # branch flows of the last solve (m3/s), N_BRANCHES slots
ST_XEND = ST_Q + N_BRANCHES     # cylinder (N_CYL) and tension displacements the node
                                # volumes were solved at (m): the oil pressures belong to them
ST_THETA = ST_XEND + N_CYL + 1  # gas temperature / wall temperature per cylinder
                                # (gas_heat_transfer), at the ST_XEND displacement
ST_NEWTON = ST_THETA + N_CYL    # solver statistics: Newton iterations since start
ST_SPLITS = ST_NEWTON + 1       # substeps that had to be split to converge
ST_DSDT = ST_SPLITS + 1         # rate of change of the non-chamber nodes' oil (m3/s) over
                                # the last converged substep: the next solve's predictor
N_STATE = ST_DSDT + N_NODES - N_CYL

# --- outputs ----------------------------------------------------------------------
# per cylinder block of OUT_CYL_STRIDE values, cylinder i at i * OUT_CYL_STRIDE
OC_FORCE = 0        # total force (N, compression positive)
OC_P_GAS = 1        # gas pressure (Pa abs)
OC_P_OIL = 2        # oil chamber pressure (Pa abs)
OC_FLOW = 3         # oil flow into the chamber (m3/s)
OC_FRICTION = 4     # LuGre friction force (N)
OC_STOP_FORCE = 5   # end-stop contact force (N)
OC_STOP = 6         # end-stop flag (+1 top, -1 bottom, 0 free)
OUT_CYL_STRIDE = 7
OUT_TENSION_FORCE = N_CYL * OUT_CYL_STRIDE
OUT_TENSION_PRESSURE = OUT_TENSION_FORCE + 1
OUT_ACC_A_PRESSURE = OUT_TENSION_FORCE + 2
OUT_ACC_B_PRESSURE = OUT_TENSION_FORCE + 3
OUT_LINE_PRESSURE = OUT_TENSION_FORCE + 4
OUT_PUMP_PRESSURE = OUT_TENSION_FORCE + 5
OUT_VALVE_OPENING = OUT_TENSION_FORCE + 6   # 4 slots
OUT_OIL_TOTAL = OUT_VALVE_OPENING + 4
N_OUTPUTS = OUT_OIL_TOTAL + 1

__all__ = [k for k in dict(globals()) if k.isupper()]

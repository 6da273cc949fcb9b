"""Benchmark of the tracked chassis: speed of band and chain, per-step interface cost, EF of both.

Case: 20 s over the trapezoidal barrier (176 mm) at 1 km/h, 1 ms physics step, the
suspension forces from a linear spring-damper computed in Python every step through the
public API (get_value / set_value / do_step): F_i = F_static_i + k (x_i - x_static) + c v_i,
k = 60 kN/m, c = 4 kN s/m (about the Table 1 gas spring's stiffness at static load).
Band and chain run twice each: on numba (the defaults: chassis.band_dynamics and
chassis.chain_dynamics) and on PyBullet (band_integrator / chain_integrator "pybullet", the
references). Reported (JSON on stdout): median real-time factors (simulated time / wall time, and
simulated time / this process's CPU time, which is what one free core would give when the
machine is shared; the load average is printed too) of several runs each, the per-step cost of reading six joint states and applying six forces (raw
PyBullet calls and through the chassis API), and EF for band and chain on the same run.

EF (paper 5.1) = sum over BA, BD, AA, PA of (max|s| / rms(s))^2; BA hull vertical
acceleration, BD hull vertical displacement from static equilibrium, AA pitch
acceleration, PA pitch angle. Window: t = 2 s .. 20 s (after the flat run-in); static
equilibrium: mean hull z and pitch over t = 1 s .. 2 s (the chain settles lower than its
start: its tension pulls the hull down). Accelerations are the chassis' measured ones
(velocity change per step); EF is given for 1 ms samples and for 10 ms means (a 10 ms
communication step), since the chain's shoe contacts put 1 ms spikes into the accelerations.
Both are deterministic for one setup (fresh runs give identical EF); the chain's EF is
still listed per run, and it is sensitive to small model changes (its shoe contacts are
chaotic: 1 ms EF 70..96 across the chain variants tried while building it).

Usage: .venv/bin/python bench/bench_chassis.py [--runs-band 5] [--runs-chain 3] [--runs-chain-pybullet 3] [--quick]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pybullet as pb  # noqa: E402

from chassis import ChassisParameters, Road, TrackedChassis  # noqa: E402

__all__ = ["crest_factor", "evaluation_function", "traverse", "main"]

K_N_PER_M = 60e3
C_NS_PER_M = 4e3
T_END_S = 20.0
WINDOW_S = (2.0, 20.0)
STATIC_WINDOW_S = (1.0, 2.0)


def crest_factor(s: np.ndarray) -> float:
    """max|s| / rms(s) (dimensionless)."""
    return float(np.max(np.abs(s)) / np.sqrt(np.mean(s**2)))


def evaluation_function(ba: np.ndarray, bd: np.ndarray, aa: np.ndarray, pa: np.ndarray) -> dict[str, float]:
    """Paper's EF: the sum of squared crest factors, with each CF."""
    cf = {"CF_BA": crest_factor(ba), "CF_BD": crest_factor(bd), "CF_AA": crest_factor(aa), "CF_PA": crest_factor(pa)}
    return {"EF": sum(v * v for v in cf.values()), **cf}


def _params(track: str, integrator: str) -> ChassisParameters:
    """The defaults with the track's integrator (band_integrator or chain_integrator)."""
    return ChassisParameters(**{f"{track}_integrator": integrator})


def traverse(track: str, *, t_end: float = T_END_S, record: bool = True, integrator: str = "numba") -> dict:
    """One traverse; returns wall time, simulated time and (record=True) the four signals at 1 ms.

    integrator: the track's (numba or pybullet: ChassisParameters.band_integrator / chain_integrator)."""
    ch = TrackedChassis(params=_params(track, integrator), road=Road(kind="trapezoid"), track=track)
    p = ch.params
    h = p.physics_step_s
    n = int(round(t_end / h))
    f0 = ch.static_cylinder_forces()
    x0 = p.static_compression_m
    xs = [f"cylinder[{i}].displacement" for i in range(1, 7)]
    vs = [f"cylinder[{i}].velocity" for i in range(1, 7)]
    fs = [f"cylinder[{i}].force" for i in range(1, 7)]
    get, put, step = ch.get_value, ch.set_value, ch.do_step
    sig = np.zeros((n, 4)) if record else None
    rear = []  # contact force of wheels 5, 6 every 10 steps: slack track shows as zero
    t0 = time.perf_counter()
    c0 = time.process_time()
    for s in range(n):
        for i in range(6):
            put(fs[i], f0[i] + K_N_PER_M * (get(xs[i]) - x0) + C_NS_PER_M * get(vs[i]))
        step(s * h, h)
        if record:
            sig[s, 0] = get("hull.az")
            sig[s, 1] = get("hull.z")
            sig[s, 2] = get("hull.pitch_acc")
            sig[s, 3] = get("hull.pitch")
            if s % 10 == 0:
                rear.append((get("wheel[5].contact_force"), get("wheel[6].contact_force")))
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    ch.close()
    return {"wall_s": wall, "cpu_s": cpu, "sim_s": n * h, "signals": sig, "h": h, "rear": np.array(rear)}


def ef_of(signals: np.ndarray, h: float, mean_over: int) -> dict[str, float]:
    """EF over WINDOW_S; BD and PA from their means over STATIC_WINDOW_S; samples averaged over
    `mean_over` physics steps (accelerations: mean acceleration of the interval)."""
    n = signals.shape[0] // mean_over * mean_over
    s = signals[:n].reshape(-1, mean_over, 4).mean(axis=1)
    t = (np.arange(s.shape[0]) + 1) * mean_over * h
    st = (t > STATIC_WINDOW_S[0]) & (t <= STATIC_WINDOW_S[1])
    win = (t > WINDOW_S[0]) & (t <= WINDOW_S[1])
    z_eq = s[st, 1].mean()
    th_eq = s[st, 3].mean()
    return evaluation_function(s[win, 0], s[win, 1] - z_eq, s[win, 2], s[win, 3] - th_eq)


def interface_cost(track: str, n: int = 20000, repeats: int = 3, integrator: str = "numba") -> dict[str, float]:
    """Per-step cost (us, median of `repeats`, CPU time of this process) of the exchange and
    of a physics step: the raw PyBullet calls that read six joint states and apply six forces
    (PyBullet worlds only), the chassis API per value (12 get_value + 6 set_value + the
    spring-damper arithmetic), the bulk paths a unit uses every macro step (output_reader of
    all 27 outputs + input_writer of the 7 forces), and a whole do_step of one 1 ms physics step."""
    ch = TrackedChassis(params=_params(track, integrator), road=Road(kind="flat"), track=track)
    xs = [f"cylinder[{i}].displacement" for i in range(1, 7)]
    vs = [f"cylinder[{i}].velocity" for i in range(1, 7)]
    fs = [f"cylinder[{i}].force" for i in range(1, 7)]
    f0 = ch.static_cylinder_forces()
    get, put = ch.get_value, ch.set_value
    read = ch.output_reader([v.name for v in ch.variables() if v.causality == "output"])
    write = ch.input_writer(fs + ["tension.force"])
    u = f0 + [ch.params.default_tension_force_n]
    raw, api, bulk, step = [], [], [], []
    m = n // 20 if track == "chain" and integrator == "pybullet" else n // 2
    for _ in range(repeats):
        if ch._cid is not None:
            body, cid = ch._body, ch._cid
            joints = list(range(3, 9))
            forces = [-f for f in f0]
            t0 = time.process_time()
            for _ in range(n):
                pb.getJointStates(body, joints, physicsClientId=cid)
                pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=forces, physicsClientId=cid)
            raw.append((time.process_time() - t0) / n * 1e6)
        t0 = time.process_time()
        for _ in range(n):
            for i in range(6):
                put(fs[i], f0[i] + K_N_PER_M * get(xs[i]) + C_NS_PER_M * get(vs[i]))
        api.append((time.process_time() - t0) / n * 1e6)
        t0 = time.process_time()
        for _ in range(n):
            read()
            write(u)
        bulk.append((time.process_time() - t0) / n * 1e6)
        t0 = time.process_time()
        for s in range(m):
            ch.do_step(s * 0.001, 0.001)
        step.append((time.process_time() - t0) / m * 1e6)
    ch.close()
    out = {"api_12_get_6_set_plus_spring_us": statistics.median(api),
           "bulk_read_27_write_7_us": statistics.median(bulk), "do_step_us": statistics.median(step)}
    if raw:
        out["raw_pybullet_read6_apply6_us"] = statistics.median(raw)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs-band", type=int, default=5)
    ap.add_argument("--runs-chain", type=int, default=3)
    ap.add_argument("--runs-chain-pybullet", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="2 s traverses, 1 run each (smoke test)")
    args = ap.parse_args(argv)
    t_end = 2.0 if args.quick else T_END_S
    rb = 1 if args.quick else args.runs_band
    rc = 1 if args.quick else args.runs_chain
    rcp = 1 if args.quick else args.runs_chain_pybullet
    load0 = os.getloadavg()[0]
    out: dict = {"case": "trapezoid 176 mm, 1 km/h, 1 ms physics step, spring-damper via the chassis API",
                 "t_end_s": t_end, "cpu_count": os.cpu_count()}
    band = [traverse("band", t_end=t_end, record=(i == 0)) for i in range(rb)]  # deterministic
    band_pb = [traverse("band", t_end=t_end, record=False, integrator="pybullet") for i in range(rb)]
    chain = [traverse("chain", t_end=t_end, record=True) for i in range(rc)]
    chain_pb = [traverse("chain", t_end=t_end, record=True, integrator="pybullet") for i in range(rcp)]
    for name, runs, target in (("band", band, 20.0), ("band_pybullet", band_pb, 20.0), ("chain", chain, 2.0),
                               ("chain_pybullet", chain_pb, 1.0)):
        rtf = [r["sim_s"] / r["wall_s"] for r in runs]
        rtf_cpu = [r["sim_s"] / r["cpu_s"] for r in runs]
        out[name] = {"real_time_factor_median": statistics.median(rtf), "runs": rtf,
                     "real_time_factor_cpu_time_median": statistics.median(rtf_cpu), "runs_cpu_time": rtf_cpu,
                     "target": target}
    out["interface_cost_band"] = interface_cost("band")
    out["interface_cost_band_pybullet"] = interface_cost("band", integrator="pybullet")
    out["interface_cost_chain"] = interface_cost("chain", n=5000)
    out["interface_cost_chain_pybullet"] = interface_cost("chain", n=5000, integrator="pybullet")
    if not args.quick:
        for label, mean_over in (("ef_1ms", 1), ("ef_10ms_means", 10)):
            eb = ef_of(band[0]["signals"], band[0]["h"], mean_over)
            out[label] = {"band": eb}
            for name, runs in (("chain", chain), ("chain_pybullet", chain_pb)):
                ecs = [ef_of(r["signals"], r["h"], mean_over) for r in runs]
                ec = {k: statistics.median(e[k] for e in ecs) for k in ecs[0]}
                out[label] |= {f"{name}_median": ec, f"{name}_EF_runs": [e["EF"] for e in ecs],
                               f"EF_ratio_{name}_over_band": ec["EF"] / eb["EF"]}
    if not args.quick:
        for name, runs in (("band", band), ("chain", chain), ("chain_pybullet", chain_pb)):
            r = runs[0]["rear"]
            t = np.arange(len(r)) * 10 * runs[0]["h"]
            win = t > WINDOW_S[0]
            out[name]["rear_wheels_unloaded_fraction"] = {
                "wheel5": float(np.mean(r[win, 0] < 1.0)), "wheel6": float(np.mean(r[win, 1] < 1.0)),
                "note": "share of 10 ms samples (t > 2 s) with < 1 N on the wheel (slack track / lifted)"}
    out["loadavg_1min_start_end"] = [load0, os.getloadavg()[0]]
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

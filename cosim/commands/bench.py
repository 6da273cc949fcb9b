"""`cosim bench --frequency 0.5 --amplitude 0.015 0.030 0.045 [--out DIR]`: the paper's bench through the FMU.

Drives cylinder[1] of the project's hydropneumatic FMU (built on demand) with the
single-cylinder bench's sine, x = A r(t) sin(2 pi f t) with a one-period ramp, one run
per amplitude, and writes into DIR (default runs/bench): the runs in the bench data
format (experiment.yaml + one CSV per run; `cosim diagnose DIR` reads it unchanged),
fig8_friction.png and fig9_force.png (the paper's Figs. 8-9), and bench.json with the
force jumps at the stroke ends. --sensor-noise adds the bench's sensor noise; --set
changes FMU parameters (e.g. --set gas_heat_transfer=true). A non-empty DIR is refused
(exit 2) unless --force. Exit codes: 0 ok, 2 bad input, 1 the FMU failed (the runs
finished before it are kept, listed in experiment.yaml).
"""
from __future__ import annotations

import argparse
import math
import sys

from cosim.errors import BadInput

__all__ = ["register", "run", "parse_set"]


def parse_set(items) -> dict:
    """['name=value', ...] -> {name: bool|float}; BadInput naming the item otherwise."""
    import yaml

    out = {}
    for item in items or ():
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise BadInput(f"--set {item!r}: expected NAME=VALUE, e.g. gas_heat_transfer=true")
        try:
            val = yaml.safe_load(text)
        except yaml.YAMLError:
            val = None
        if isinstance(val, bool):
            out[name.strip()] = val
        elif isinstance(val, (int, float)) and math.isfinite(val):
            out[name.strip()] = float(val)
        else:
            raise BadInput(f"--set {item!r}: {text!r} is not a finite number or true/false")
    return out


def _positive(what, upper):
    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (0 < v <= upper):
            raise argparse.ArgumentTypeError(f"{what} {text} must be > 0 and <= {upper:g}")
        return v

    return conv


def register(subparsers) -> None:
    """Add the `bench` sub-command."""
    p = subparsers.add_parser("bench", help="the paper's single-cylinder bench (Figs. 8-9) through the FMU",
                              description=__doc__.split("\n\n", 1)[1].replace("\n", " "))
    p.add_argument("--frequency", type=_positive("frequency (Hz)", 50.0), default=0.5, help="shaker frequency, Hz (default 0.5)")
    p.add_argument("--amplitude", type=_positive("amplitude (m)", 0.155), nargs="+", default=[0.015, 0.030, 0.045],
                   help="one or more amplitudes, m (default: the paper's 0.015 0.030 0.045)")
    p.add_argument("--duration", type=_positive("duration (s)", 3600.0), default=None,
                   help="seconds per run (default: the ramp period plus four periods)")
    p.add_argument("--sample-rate", type=_positive("sample rate (Hz)", 1e5), default=1000.0,
                   help="samples (and FMU steps) per second (default 1000)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="an FMU parameter, e.g. gas_heat_transfer=true or lugre_static_force=350 (repeatable)")
    p.add_argument("--sensor-noise", type=float, default=0.0, metavar="SCALE",
                   help="add SCALE x the bench's sensor noise to the written signals (default 0: the FMU's clean outputs)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    p.add_argument("--out", default="runs/bench", help="output folder (default runs/bench)")
    p.add_argument("--force", action="store_true", help="write into a non-empty --out folder")
    p.add_argument("--quiet", action="store_true", help="no table on stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the bench; prints the stroke-end force jumps per run."""
    import json

    from cosim.diagnose.fmu_bench import (bench_figures, fmu_parameters, run_bench, stroke_end_jumps,
                                          write_bench_dataset)
    from cosim.diagnose.outputs import check_output_folder, write_text_atomic
    from cosim.errors import RunFailed

    if not (math.isfinite(args.sensor_noise) and 0.0 <= args.sensor_noise <= 100.0):
        raise BadInput(f"--sensor-noise {args.sensor_noise}: must be between 0 and 100 (a multiple of the sensor noise)")
    overrides = parse_set(args.set)
    out = check_output_folder(args.out, flag="--out", force=args.force)
    from cosim.run import builtin_fmu_path

    fmu = builtin_fmu_path()
    params = fmu_parameters(fmu, overrides)
    # the stroke the piston has: top stop at L - top_stop_gas_length, bottom at -(stroke - L)
    top = params["gas_chamber_length"] - params["top_stop_gas_length"]
    bottom = params["stroke"] - params["gas_chamber_length"]
    for a in args.amplitude:
        if a > min(top, bottom):
            print(f"cosim bench: note: amplitude {a:g} m reaches an end stop (free travel +{top:.4g} / -{bottom:.4g} m)",
                  file=sys.stderr)
    out.mkdir(exist_ok=True)
    done = []
    failure = None
    ramp_s = 1.0 / args.frequency
    for a in args.amplitude:
        try:
            done += run_bench(fmu, [(args.frequency, a)], duration_s=args.duration, sample_rate_hz=args.sample_rate,
                              parameters=overrides)
        except RunFailed as exc:
            failure = exc
            break
        write_bench_dataset(out, done, parameters=params, noise_scale=args.sensor_noise, seed=args.seed,
                            sample_rate_hz=args.sample_rate)
    summary = {"fmu": str(fmu), "parameters_set": overrides, "frequency_hz": args.frequency,
               "sensor_noise_scale": args.sensor_noise, "jump_offset_s": None, "runs": []}
    a1 = math.pi / 4 * params["bore_diameter"] ** 2
    for k, r in enumerate(done):
        jumps = stroke_end_jumps(r.t, r.x, r.v, r.force, r.frequency_hz, skip_s=ramp_s)
        v0 = a1 * params["gas_chamber_length"]
        entry = {"file": f"run{k + 1:02d}_{r.name}.csv", "amplitude_m": r.amplitude_m,
                 "force_min_n": float(r.force.min()), "force_max_n": float(r.force.max()),
                 "static_gas_force_at_ends_n": [
                     float((params["gas_precharge_pressure"] * (v0 / (v0 - a1 * x)) ** params["gas_polytropic_index"]
                            - params["ambient_pressure"]) * a1) for x in (r.amplitude_m, -r.amplitude_m)],
                 "stroke_end_jumps": jumps}
        for j in jumps:  # the steady LuGre sliding force reverses: 2 (g(v) + sigma2 v)
            vj = j["speed_m_s"]
            g = params["lugre_coulomb_force"] + (params["lugre_static_force"] - params["lugre_coulomb_force"]) * math.exp(
                -((vj / params["lugre_stribeck_velocity"]) ** 2))
            j["steady_friction_reversal_n"] = 2.0 * (g + params["lugre_sigma2"] * vj)
        for end in ("top", "bottom"):
            js = [j["jump_n"] for j in jumps if j["end"] == end]
            entry[f"mean_jump_{end}_n"] = sum(js) / len(js) if js else None
        summary["runs"].append(entry)
    from cosim.diagnose.fmu_bench import JUMP_OFFSET_S

    summary["jump_offset_s"] = JUMP_OFFSET_S
    write_text_atomic(out / "bench.json", json.dumps(summary, indent=2))
    if done:
        bench_figures(out, done, skip_s=ramp_s)
    if not args.quiet:
        print(f"bench: {len(done)} run(s) at {args.frequency:g} Hz -> {out} (experiment.yaml, CSVs, fig8_friction.png, fig9_force.png, bench.json)")
        print("amplitude  force min..max (N)  stroke-end jump top / bottom (N)")
        for e in summary["runs"]:
            top_j, bot_j = e["mean_jump_top_n"], e["mean_jump_bottom_n"]
            fmt = lambda v: "-" if v is None else f"{v:.0f}"  # noqa: E731
            print(f"{e['amplitude_m'] * 1000:6.1f} mm  {e['force_min_n']:7.0f}..{e['force_max_n']:<7.0f}  {fmt(top_j)} / {fmt(bot_j)}")
    if failure is not None:
        raise RunFailed(f"{failure}; the {len(done)} run(s) before it are kept in {out}")
    return 0

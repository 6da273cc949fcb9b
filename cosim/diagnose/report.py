"""JSON summary, plots (matplotlib, Agg) and a short markdown report of a diagnosis.

Errors in the JSON: ``heldout_error`` is normalised by the sensor noise (1.0 = noise
level), overall over the three channels; ``*_channels`` give each channel normalised and
as an RMS in its own unit (N, Pa). ``gain`` = 1 - E_extended / E_baseline (held-out).
``criterion`` = information-criterion difference to the calibrated baseline (negative:
the extension is better), effective sample sizes from the residual autocorrelation.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from cosim.diagnose.engine import CHANNELS, GAIN_MIN, IC_MIN, SCREEN_IC, Z_MIN
from cosim.diagnose.outputs import write_text_atomic
from cosim.diagnose.rig import simulate_runs
from cosim.diagnose.uncertainty import MEANING

__all__ = ["as_json", "write_json", "write_report"]

_UNITS = {"force": "N", "p_gas": "Pa", "p_oil": "Pa"}


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _g(x, fmt=".3g"):
    return "unbounded" if x is None else format(x, fmt)


def _iv(lo, hi):
    """An interval with the digits that tell its ends apart (3 significant at least)."""
    if lo is None or hi is None:
        return f"[{_g(lo)}, {_g(hi)}]"
    scale = max(abs(lo), abs(hi), 1e-300)
    digits = 3 if hi <= lo else max(3, min(10, 2 + math.ceil(-math.log10(max((hi - lo) / scale, 1e-12)))))
    return f"[{lo:.{digits}g}, {hi:.{digits}g}]"


def _channels(ms, noise):
    sig = (noise[0], noise[1], noise[1])
    return {c: {"normalised": _num(math.sqrt(m)), "rms": _num(math.sqrt(m) * s), "unit": _UNITS[c]}
            for c, m, s in zip(CHANNELS, ms, sig)}


def _params(fr):
    """Parameters of a fit; a screened candidate's stage-1 fit has no intervals (None)."""
    return {n: {"value": _num(fr.values[n]), "fitted": _num(fr.fitted[n]),
                "interval95": [_num(v) for v in fr.intervals[n]] if n in fr.intervals else None,
                "identifiable": fr.identifiable.get(n)} for n in fr.names}


def _opt(x):
    return None if x is None else _num(x)


def as_json(r) -> dict:
    """The diagnosis as a JSON-able dict (see module docstring for the meaning of each field)."""
    base = r.baseline_fit
    ms_nom = [float(np.mean(np.concatenate([x[c * (len(x) // 3):(c + 1) * (len(x) // 3)] ** 2 for x in r.nominal_residuals]))) for c in range(3)]
    out = {
        "dataset": str(r.dataset.path),
        "cause": r.cause,
        "nominal": {"error": _num(math.sqrt(np.mean(ms_nom))), "error_channels": _channels(ms_nom, r.noise)},
        "baseline": {
            "heldout_error": _num(r.baseline_heldout_error),
            "heldout_channels": _channels(r.baseline_heldout_channels, r.noise),
            "parameters": _params(base),
            "unidentifiable": [n for n in base.names if not base.identifiable[n]],
            "n_eff": _num(base.n_eff), "n_samples": base.n,
            "calibration_model_runs": r.calibration_model_runs,
        },
        "candidates": [],
        "model_runs": r.model_runs,
        "runs_simulated": r.runs_simulated,
        "paper_ga_model_runs": 40000,
        "wall_time_s": _num(r.wall_time_s),
        "interval_meaning": MEANING,
        "decision_rule": (f"cause = candidate with the lowest held-out error among those with held-out z > {Z_MIN:g}, "
                          f"gain > {GAIN_MIN:g} and criterion < {IC_MIN:g}; else none. A candidate whose stage-1 "
                          f"criterion (friction held at the baseline) is not below {SCREEN_IC:g} is screened out"),
    }
    for c in r.candidates:
        fr = c["fit"]
        out["candidates"].append({
            "name": c["name"], "screened": c["screened"], "heldout_error": _opt(c["heldout_error"]),
            "criterion": _num(c["criterion"]), "heldout_z": _opt(c["z"]), "gain": _opt(c["gain"]), "eligible": c["eligible"],
            "heldout_channels": _channels(c["heldout_channels"], r.noise) if c["heldout_channels"] else None,
            "parameters": _params(fr), "model_runs": c["model_runs"], "stage1_criterion": _num(c["stage1_criterion"]),
        })
    sig = (r.noise[0], r.noise[1], r.noise[1])
    models = {"nominal": r.nominal_residuals, "baseline": r.baseline_residuals}
    if r.chosen is not None:
        models["extended"] = r.chosen["residuals"]
    stats = []
    for j, run in enumerate(r.dataset.runs):
        row = {"run": run.name}
        for key, res in models.items():
            n = len(res[j]) // 3
            row[key] = {c: {"rms": _num(np.sqrt(np.mean(res[j][k * n:(k + 1) * n] ** 2)) * sig[k]),
                            "mean": _num(np.mean(res[j][k * n:(k + 1) * n]) * sig[k]), "unit": _UNITS[c]}
                        for k, c in enumerate(CHANNELS)}
        stats.append(row)
    out["residual_statistics"] = stats  # model - measured, in-sample, per run
    ch = r.chosen
    if ch is not None:
        ext_ms = ch["heldout_channels"]
        out["extended"] = {"name": ch["name"], "heldout_error": _num(ch["heldout_error"]),
                           "heldout_channels": _channels(ext_ms, r.noise), "parameters": _params(ch["fit"])}
        out["gain"] = _num(ch["gain"])
    else:
        ext_ms = r.baseline_heldout_channels
        out["extended"] = {"name": "none", "heldout_error": _num(r.baseline_heldout_error),
                           "heldout_channels": _channels(ext_ms, r.noise), "parameters": {}}
        out["gain"] = 0.0
    out["gain_channels"] = {c: _num(1.0 - math.sqrt(e / b)) if b > 0 else 0.0
                            for c, e, b in zip(CHANNELS, ext_ms, r.baseline_heldout_channels)}
    return out


def write_json(r, path) -> dict:
    """Write as_json(r) to path (atomically; its folder must exist); returns the dict."""
    d = as_json(r)
    write_text_atomic(Path(path), json.dumps(d, indent=2))
    return d


def _sims(r):
    runs, h = r.dataset.runs, r.dataset.h
    sims = {"nominal": simulate_runs(runs, h, r.nominal), "baseline": simulate_runs(runs, h, r.baseline_fit.params)}
    if r.chosen is not None:
        sims["extended"] = simulate_runs(runs, h, r.chosen["fit"].params, (r.chosen["name"],))
    return sims


def evidence_figure(r, path, sims=None):
    """One picture of the evidence: the channel the extension improves most, on the run
    where it improves most: its loop (p-V, F-x or p_oil-v) and the residuals over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sims = sims or _sims(r)
    runs = r.dataset.runs
    a1 = r.nominal.bore_area_m2
    v0 = r.nominal.gas_precharge_volume_m3
    key = "extended" if "extended" in sims else "baseline"
    # channel and run with the largest held-out improvement (or the worst baseline channel)
    best = (0, 0, -1.0)
    for j, run in enumerate(runs):
        for c in range(3):
            meas = (run.force, run.p_gas, run.p_oil)[c]
            eb = np.sqrt(np.mean((sims["baseline"][j][c] - meas) ** 2))
            ee = np.sqrt(np.mean((sims[key][j][c] - meas) ** 2))
            score = eb - ee if key == "extended" else eb
            sig = r.noise[0] if c == 0 else r.noise[1]
            if score / sig > best[2]:
                best = (j, c, score / sig)
    j, c, _ = best
    run = runs[j]
    meas = (run.force, run.p_gas, run.p_oil)[c]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), dpi=80)
    if c == 1:
        xx, xl = (v0 - a1 * run.x) * 1e6, "gas volume (cm3)"
    elif c == 0:
        xx, xl = run.x * 1e3, "displacement (mm)"
    else:
        xx, xl = run.v, "velocity (m/s)"
    scale, yl = (1.0, "force (N)") if c == 0 else (1e-5, ("gas" if c == 1 else "oil") + " pressure (bar)")
    sl = slice(len(xx) // 3, None)  # steady part
    ax[0].plot(xx[sl], meas[sl] * scale, ".", ms=1, color="0.6", label="measured")
    ax[0].plot(xx[sl], sims["baseline"][j][c][sl] * scale, "-", lw=1, color="C3", label="calibrated baseline")
    if key == "extended":
        ax[0].plot(xx[sl], sims["extended"][j][c][sl] * scale, "-", lw=1, color="C0", label=f"+ {r.cause}")
    ax[0].set_xlabel(xl)
    ax[0].set_ylabel(yl)
    ax[0].set_title(run.name, fontsize=9)
    ax[0].legend(fontsize=7)
    ax[1].plot(run.t, (meas - sims["baseline"][j][c]) * scale, lw=0.6, color="C3", label="baseline residual")
    if key == "extended":
        ax[1].plot(run.t, (meas - sims["extended"][j][c]) * scale, lw=0.6, color="C0", label="extended residual")
    ax[1].set_xlabel("time (s)")
    ax[1].set_ylabel("measured - model (" + ("N" if c == 0 else "bar") + ")")
    ax[1].legend(fontsize=7)
    ax[1].set_title(f"cause: {r.cause}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_report(r, folder) -> Path:
    """Write plots and report.md of the evidence into folder; returns the markdown's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sims = _sims(r)
    runs = r.dataset.runs
    a1 = r.nominal.bore_area_m2
    v0 = r.nominal.gas_precharge_volume_m3
    nr = len(runs)

    def loops(fname, xfun, ch, xlabel, ylabel, yscale=1.0):
        fig, axs = plt.subplots(1, nr, figsize=(3.2 * nr, 3.0), dpi=80, squeeze=False)
        for j, run in enumerate(runs):
            ax = axs[0, j]
            xx = xfun(run)
            meas = (run.force, run.p_gas, run.p_oil)[ch]
            ax.plot(xx, meas * yscale, ".", ms=0.8, color="0.6", label="measured")
            for key, col in (("nominal", "C2"), ("baseline", "C3"), ("extended", "C0")):
                if key in sims:
                    ax.plot(xx, sims[key][j][ch] * yscale, lw=0.7, color=col, label=key)
            ax.set_title(run.name, fontsize=8)
            ax.set_xlabel(xlabel, fontsize=8)
            if j == 0:
                ax.set_ylabel(ylabel, fontsize=8)
                ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(folder / fname)
        plt.close(fig)

    loops("force_displacement.png", lambda rr: rr.x * 1e3, 0, "displacement (mm)", "force (N)")
    loops("force_velocity.png", lambda rr: rr.v, 0, "velocity (m/s)", "force (N)")
    loops("gas_pressure_volume.png", lambda rr: (v0 - a1 * rr.x) * 1e6, 1, "gas volume (cm3)", "p_gas (bar)", 1e-5)
    loops("oil_pressure_velocity.png", lambda rr: rr.v, 2, "velocity (m/s)", "p_oil (bar)", 1e-5)

    # residuals of the calibrated baseline against x, v, a
    fig, axs = plt.subplots(3, 3, figsize=(11, 8), dpi=80)
    for c in range(3):
        for k, (lab, get) in enumerate((("displacement (m)", lambda rr: rr.x), ("velocity (m/s)", lambda rr: rr.v),
                                        ("acceleration (m/s2)", lambda rr: rr.a))):
            ax = axs[c, k]
            for j, run in enumerate(runs):
                meas = (run.force, run.p_gas, run.p_oil)[c]
                res = meas - sims["baseline"][j][c]
                ax.plot(get(run)[::5], res[::5], ".", ms=0.6, label=run.name if c == 0 and k == 0 else None)
            ax.set_xlabel(lab, fontsize=8)
            ax.set_ylabel(f"{CHANNELS[c]} residual ({_UNITS[CHANNELS[c]]})", fontsize=8)
    axs[0, 0].legend(fontsize=6, markerscale=10)
    fig.suptitle("measured - calibrated baseline", fontsize=9)
    fig.tight_layout()
    fig.savefig(folder / "residuals_vs_motion.png")
    plt.close(fig)

    evidence_figure(r, folder / "evidence.png", sims)

    d = as_json(r)
    lines = [f"# Diagnosis of `{r.dataset.path}`", "",
             f"**Cause: `{r.cause}`**; held-out gain {d['gain']:.1%} "
             f"(error normalised by sensor noise: baseline {d['baseline']['heldout_error']:.3g}, "
             f"extended {d['extended']['heldout_error']:.3g}).", "",
             f"Model runs (one simulation of all {nr} runs each): {r.model_runs} in all, "
             f"{r.calibration_model_runs} for the baseline calibration (the paper's GA: 40,000); "
             f"wall time {r.wall_time_s:.1f} s.", "",
             MEANING, "",
             "## Residual statistics per run (measured - model, RMS and mean)", "",
             "| run | channel | nominal RMS | nominal mean | calibrated RMS | calibrated mean | extended RMS |",
             "|---|---|---|---|---|---|---|"]
    for j, run in enumerate(runs):
        for c in range(3):
            meas = (run.force, run.p_gas, run.p_oil)[c]
            rn = meas - sims["nominal"][j][c]
            rb = meas - sims["baseline"][j][c]
            re = meas - sims["extended"][j][c] if "extended" in sims else rb
            lines.append(f"| {run.name} | {CHANNELS[c]} ({_UNITS[CHANNELS[c]]}) | {np.sqrt(np.mean(rn**2)):.4g} | "
                         f"{np.mean(rn):.4g} | {np.sqrt(np.mean(rb**2)):.4g} | {np.mean(rb):.4g} | {np.sqrt(np.mean(re**2)):.4g} |")
    lines += ["", f"Sensor noise: force {r.noise[0]:g} N, pressures {r.noise[1]:g} Pa.", "",
              ]
    tables = [("Calibrated baseline (the paper's model)", d["baseline"]["parameters"])]
    if r.chosen is not None:
        tables.insert(0, (f"Named model: baseline + {r.cause}", d["extended"]["parameters"]))
    for title, params in tables:
        lines += [f"## {title}: parameters, 95 % intervals", "",
                  "| parameter | value | 95 % interval | identifiable | fitted optimum |", "|---|---|---|---|---|"]
        for n, p in params.items():
            lo, hi = p["interval95"]
            lines.append(f"| {n} | {_g(p['value'], '.6g')} | {_iv(lo, hi)} | "
                         f"{'yes' if p['identifiable'] else '**no**'} | {_g(p['fitted'], '.6g')} |")
        lines.append("")
    lines += ["", "## Candidates", "", "| extension | held-out error | gain | criterion (dIC) | held-out z | eligible | own parameter(s) |",
              "|---|---|---|---|---|---|---|"]
    for c in d["candidates"]:
        own = {k: v for k, v in c["parameters"].items() if k not in d["baseline"]["parameters"]}
        owns = ", ".join(f"{k} = {_g(v['value'], '.4g')}" + (f" {_iv(*v['interval95'])}" if v["interval95"] else "")
                         for k, v in own.items())
        if c["screened"]:
            lines.append(f"| {c['name']} | - | - | {_g(c['criterion'], '.4g')} (stage 1) | - | no (screened out) | {owns} |")
            continue
        lines.append(f"| {c['name']} | {_g(c['heldout_error'], '.4g')} | {_g(c['gain'], '.2%')} | {_g(c['criterion'], '.4g')} | {_g(c['heldout_z'])} | "
                     f"{'yes' if c['eligible'] else 'no'} | {owns} |")
    lines += ["", f"Rule: {d['decision_rule']}.", "",
              "Per-channel held-out gain of the chosen model: " + ", ".join(f"{k} {v:.1%}" for k, v in d["gain_channels"].items()), "",
              "## Plots", "", "- evidence.png: the channel and run the extension improves most",
              "- force_displacement.png, force_velocity.png, gas_pressure_volume.png, oil_pressure_velocity.png: loops, measured vs models",
              "- residuals_vs_motion.png: calibrated-baseline residuals against displacement, velocity, acceleration", ""]
    md = folder / "report.md"
    md.write_text("\n".join(lines))
    return md

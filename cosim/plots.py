"""PNG plots of a run and of a step-size study (matplotlib, Agg backend: no display needed).

Run plots read the recorded time series (columns ``time`` in s and ``unit.variable`` in
SI) and convert for reading only: strokes in mm, oil flows in L/min, forces in kN, pitch
in degrees. A plot whose columns were not recorded is skipped.
Step-study plots: error against macro step (log-log) and against wall time (cost).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

__all__ = ["plot_run", "plot_steps", "RUN_PLOTS"]

RUN_PLOTS = ("bounce_acceleration.png", "pitch.png", "strokes.png", "oil_flows.png", "forces.png")


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def plot_run(timeseries: Path | str | Any, out_dir: Path | str) -> list[Path]:
    """Write the run's PNGs into out_dir; timeseries: a recording path or a DataFrame.

    Returns the files written (bounce acceleration, pitch, the six strokes, oil flows,
    forces; each only if its columns exist).
    """
    import pandas as pd

    from cosim.observers import read_recording

    df = timeseries if isinstance(timeseries, pd.DataFrame) else read_recording(timeseries)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plt = _plt()
    t = df["time"].to_numpy()
    written: list[Path] = []

    if "chassis.hull.az" in df:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t, df["chassis.hull.az"], lw=0.8)
        ax.set(xlabel="time (s)", ylabel="bounce acceleration (m/s²)", title="Hull bounce acceleration (BA)")
        ax.grid(alpha=0.3)
        written.append(_save(fig, out / "bounce_acceleration.png"))

    if "chassis.hull.pitch" in df:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        axes[0].plot(t, df["chassis.hull.pitch"] * 180 / math.pi, lw=0.8)
        axes[0].set(ylabel="pitch (deg, nose up +)", title="Hull pitch (PA) and pitch acceleration (AA)")
        if "chassis.hull.pitch_acc" in df:
            axes[1].plot(t, df["chassis.hull.pitch_acc"], lw=0.8, color="C1")
        axes[1].set(xlabel="time (s)", ylabel="pitch acc. (rad/s²)")
        for a in axes:
            a.grid(alpha=0.3)
        written.append(_save(fig, out / "pitch.png"))

    def six(pattern: str) -> list[tuple[int, str]]:
        return [(i, pattern.format(i=i)) for i in range(1, 7) if pattern.format(i=i) in df]

    strokes = six("chassis.cylinder[{i}].displacement") or six("hydraulics.cylinder[{i}].displacement")
    if strokes:
        fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True, sharey=True)
        for ax, (i, col) in zip(axes.flat, strokes):
            ax.plot(t, df[col] * 1e3, lw=0.8)
            ax.set_title(f"cylinder {i}", fontsize=9)
            ax.grid(alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel("time (s)")
        for ax in axes[:, 0]:
            ax.set_ylabel("stroke (mm, compr. +)")
        fig.suptitle("Cylinder strokes (1 = front)")
        written.append(_save(fig, out / "strokes.png"))

    flows = six("hydraulics.cylinder[{i}].oil_flow")
    if flows:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for i, col in flows:
            ax.plot(t, df[col] * 6e4, lw=0.8, label=f"cyl {i}")
        ax.set(xlabel="time (s)", ylabel="oil flow into chamber (L/min)", title="Oil flows")
        ax.legend(fontsize=7, ncol=6)
        ax.grid(alpha=0.3)
        written.append(_save(fig, out / "oil_flows.png"))

    forces = six("hydraulics.cylinder[{i}].force") or six("chassis.cylinder[{i}].force")
    if forces:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for i, col in forces:
            ax.plot(t, df[col] / 1e3, lw=0.8, label=f"cyl {i}")
        if "hydraulics.tension.force" in df:
            ax.plot(t, df["hydraulics.tension.force"] / 1e3, lw=0.8, ls="--", color="k", label="tension")
        ax.set(xlabel="time (s)", ylabel="force (kN, compr. +)", title="Cylinder forces")
        ax.legend(fontsize=7, ncol=7)
        ax.grid(alpha=0.3)
        written.append(_save(fig, out / "forces.png"))
    return written


def plot_steps(rows: Any, out_dir: Path | str) -> list[Path]:
    """Error vs macro step and error vs wall time, one line per algorithm/extrapolation.

    rows: DataFrame with algorithm, extrapolation, macro_step_s, error, wall_time_s,
    status. Diverged points are drawn as crosses at the top of the axis.
    """
    out = Path(out_dir)
    plt = _plt()
    written = []
    ok = rows[(rows["status"] == "ok") & rows["error"].notna() & (rows["error"] > 0)]
    for xcol, xlabel, name in (("macro_step_s", "macro step (s)", "error_vs_step.png"),
                               ("wall_time_s", "wall time (s)", "error_vs_cost.png")):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for (alg, ex), g in rows.groupby(["algorithm", "extrapolation"], sort=False):
            g = g.sort_values(xcol)
            gok = g[g.index.isin(ok.index)]
            (line,) = ax.plot(gok[xcol], gok["error"], marker="o", ms=4, label=f"{alg} / {ex}")
            bad = g[g["status"] != "ok"]
            if len(bad) and len(ok):
                ax.plot(bad[xcol], [ok["error"].max() * 2] * len(bad), "x", color=line.get_color())
        ax.set_xscale("log")
        if len(ok):
            ax.set_yscale("log")
        ax.set(xlabel=xlabel, ylabel="normalised RMS error (bounce, pitch acc.)",
               title="Step-size study" + (" (x: diverged)" if (rows["status"] != "ok").any() else ""))
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        written.append(_save(fig, out / name))
    return written

"""Plots of a sweep's results: each metric against the first numeric swept parameter.

One line per base scenario (and per combination of the other swept parameters);
parameter values on the x axis in the scenario's units (SI; metres are shown in mm
when the path ends in a length name). Only rows with status ok are drawn.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["plot_sweep", "PLOTTED_METRICS"]

PLOTTED_METRICS = ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc")
_LENGTH_NAMES = ("diameter", "length", "_m")


def _axis(path: str) -> tuple[str, float]:
    name = path.split(".")[-1]
    if any(k in name for k in _LENGTH_NAMES):
        return f"{name} (mm)", 1e3
    return name, 1.0


def plot_sweep(out_dir: str | Path, swept_paths: list[str]) -> list[Path]:
    """Write ``out_dir/plots/<metric>.png`` from ``out_dir/sweep.csv``; return the files.

    x axis: the first swept path with numeric values (else the first, as categories).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    out_dir = Path(out_dir)
    df = pd.read_csv(out_dir / "sweep.csv")
    df = df[df["status"] == "ok"]
    if df.empty or not swept_paths:
        return []
    numeric = [p for p in swept_paths if pd.api.types.is_numeric_dtype(df[p])]
    x = numeric[0] if numeric else swept_paths[0]
    others = [p for p in swept_paths if p != x]
    label, scale = _axis(x) if numeric else (x.split(".")[-1], 1.0)
    folder = out_dir / "plots"
    folder.mkdir(exist_ok=True)
    written = []
    for metric in PLOTTED_METRICS:
        if metric not in df or df[metric].isna().all():
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        for key, group in df.groupby(["scenario", *others], sort=False):
            key = key if isinstance(key, tuple) else (key,)
            name = ", ".join([str(key[0])] + [f"{p.split('.')[-1]}={v}" for p, v in zip(others, key[1:])])
            g = group.sort_values(x)
            ax.plot(g[x] * scale if numeric else g[x].astype(str), g[metric], marker="o", label=name)
        ax.set_xlabel(label)
        ax.set_ylabel(metric)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = folder / f"{metric}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written

"""A stage's results on disk: design, outputs, indices (CSV + JSON), ranked tables, plots.

Per stage folder: ``design.json`` (the points, reused on --resume), ``outputs.csv`` (a row
per point: its parameter values and every output), ``indices.csv`` / ``indices.json`` (per
output and parameter: mu*, its confidence, mu, sigma for Morris; S1, ST and their
confidence for Sobol'), ``report.md`` (the top parameters per output, then a ranked
table per output) and ``plots/<output>.png`` (mu* against sigma for Morris, S1/ST bars for
Sobol').
"""
from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["write_outputs", "write_indices", "ranked_markdown", "plot_indices", "safe_name", "fmt"]

_KEYS = {"morris": ("mu_star", "mu_star_conf", "mu", "sigma"), "sobol": ("S1", "S1_conf", "ST", "ST_conf")}
_RANK = {"morris": "mu_star", "sobol": "ST"}


def safe_name(name: str) -> str:
    """A file name for an output."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", name)


def fmt(x: Any) -> str:
    """A number in a table: 4 significant digits, 'n/a' for NaN/None."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def _cell(x: Any) -> str:
    if hasattr(x, "dtype") and getattr(x, "shape", None) == ():
        x = x.item()  # numpy scalars: written as Python numbers
    return "" if isinstance(x, float) and not math.isfinite(x) else repr(x) if isinstance(x, float) else str(x)


def write_outputs(path: Path, names: Sequence[str], points: Sequence[Sequence[float]],
                  outputs: Sequence[Mapping[str, float]], extra: Sequence[Mapping[str, Any]] | None = None) -> None:
    """outputs.csv: point index, x.<parameter>, any extra columns, then every output
    (union over the points, first-seen order); floats with repr (exact)."""
    cols: dict[str, None] = {}
    for o in outputs:
        cols.update(dict.fromkeys(o))
    extra_cols = list(dict.fromkeys(k for e in (extra or []) for k in e))
    header = ["point", *(f"x.{n}" for n in names), *extra_cols, *cols]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for i, (x, o) in enumerate(zip(points, outputs)):
            e = extra[i] if extra else {}
            w.writerow([i, *map(_cell, map(float, x)), *(_cell(e.get(c, "")) for c in extra_cols),
                        *(_cell(o.get(c, math.nan)) for c in cols)])


def write_indices(folder: Path, method: str, names: Sequence[str], indices: Mapping[str, Mapping[str, Any]]) -> None:
    """indices.csv (output, parameter, rank, the method's indices) and indices.json."""
    keys = _KEYS[method]
    with (folder / "indices.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["output", "parameter", "rank", *keys])
        for out, per in indices.items():
            for rank, n in enumerate(_ranked(per, names, method), start=1):
                w.writerow([out, n, rank, *(_cell(per[n][k]) for k in keys)])
    (folder / "indices.json").write_text(json.dumps(
        {"method": method, "parameters": list(names),
         "indices": {o: {k: ({kk: (None if isinstance(vv, float) and not math.isfinite(vv) else vv)
                              for kk, vv in v.items()} if isinstance(v, dict) else v)
                         for k, v in per.items()} for o, per in indices.items()}}, indent=1))


def _ranked(per: Mapping[str, Any], names: Sequence[str], method: str) -> list[str]:
    key = _RANK[method]

    def score(n: str) -> float:
        v = per[n][key]
        return -v if isinstance(v, float) and math.isfinite(v) else math.inf

    return sorted(names, key=lambda n: (score(n), list(names).index(n)))


def ranked_markdown(title: str, method: str, names: Sequence[str], indices: Mapping[str, Mapping[str, Any]],
                    *, intro: Sequence[str] = (), top: int = 3) -> str:
    """The stage's report: the top parameters per output, then a ranked table per output."""
    keys = _KEYS[method]
    key = _RANK[method]
    lines = [f"# {title}", "", *intro, ""]
    lines += [f"## Top {top} parameters per output (by {key})", "",
              "| output | " + " | ".join(f"#{i}" for i in range(1, top + 1)) + " |",
              "|---|" + "---|" * top]
    for out, per in indices.items():
        cells = []
        for n in _ranked(per, names, method)[:top]:
            v = per[n][key]
            cells.append(f"{n} ({fmt(v)})")
        lines.append(f"| {out} | " + " | ".join(cells) + " |")
    lines.append("")
    for out, per in indices.items():
        note = ""
        if "trajectories_dropped" in per and per["trajectories_dropped"]:
            note = f" ({per['trajectories_dropped']} trajectories with a failed run dropped)"
        if per.get("failed_runs"):
            note = f" ({per['failed_runs']} failed runs: no indices)"
        lines += [f"### {out}{note}", "", "| parameter | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
        for n in _ranked(per, names, method):
            lines.append(f"| {n} | " + " | ".join(fmt(per[n][k]) for k in keys) + " |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def plot_indices(folder: Path, method: str, names: Sequence[str], indices: Mapping[str, Mapping[str, Any]]
                 ) -> list[Path]:
    """plots/<output>.png per output some parameter moves: mu* vs sigma (Morris), S1/ST bars
    (Sobol'); returns the files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    folder = folder / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for out, per in indices.items():
        if method == "morris":
            mu = np.array([per[n]["mu_star"] for n in names], dtype=float)
            sd = np.array([per[n]["sigma"] for n in names], dtype=float)
            cf = np.array([per[n]["mu_star_conf"] for n in names], dtype=float)
            if not (np.nan_to_num(mu) > 0).any():
                continue  # no parameter moves it: nothing to draw
            fig, ax = plt.subplots(figsize=(6.5, 4.5))
            ax.errorbar(mu, sd, xerr=np.nan_to_num(cf), fmt="o", ms=4, capsize=2)
            for n, x, y in zip(names, mu, sd):
                if math.isfinite(x) and math.isfinite(y):
                    ax.annotate(n, (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
            ax.set_xlabel("mu* (mean |elementary effect| per full range)")
            ax.set_ylabel("sigma")
        else:
            s1 = np.array([per[n]["S1"] for n in names], dtype=float)
            st = np.array([per[n]["ST"] for n in names], dtype=float)
            if not (np.nan_to_num(st) > 0).any():
                continue
            fig, ax = plt.subplots(figsize=(max(5.0, 0.9 * len(names) + 2), 4.0))
            i = np.arange(len(names))
            ax.bar(i - 0.2, s1, 0.4, yerr=[per[n]["S1_conf"] for n in names], label="S1", capsize=2)
            ax.bar(i + 0.2, st, 0.4, yerr=[per[n]["ST_conf"] for n in names], label="ST", capsize=2)
            ax.set_xticks(i, names, rotation=30, ha="right", fontsize=8)
            ax.set_ylabel("Sobol' index")
            ax.legend(fontsize=8)
        ax.set_title(out, fontsize=9)
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        path = folder / f"{safe_name(out)}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written

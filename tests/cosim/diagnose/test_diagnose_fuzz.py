"""Fuzzing `cosim diagnose` with broken data sets (hypothesis).

Each example mutates a small valid data set (experiment.yaml: a value replaced by another
type or an extreme number, a key dropped or added, raw bytes inserted or the text cut;
a run CSV: rows dropped, duplicated, cut, fields replaced, bytes inserted, a column
scaled) and runs the real CLI with --json and --report into an output folder. Checked
against the contract of the CLI, not against its own output: the exit code is 0, 1 or 2;
no exception escapes (a traceback); the Python heap stays bounded (tracemalloc peak);
nothing is written outside the output folder and the data set's files are unchanged.
The default run tries a few examples; `-m slow` runs the long profile.
"""
from __future__ import annotations

import math
import os
import shutil
import tempfile
import tracemalloc
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from cosim.cli import main
from cosim.diagnose.synthetic import write_dataset

MAX_HEAP_BYTES = 400 << 20

_BASE: dict = {}


def _base() -> Path:
    if "dir" not in _BASE:
        d = Path(tempfile.mkdtemp(prefix="cosim-fuzz-base-"))
        write_dataset(d, seed=6, effect="none", runs=((2.0, 0.01), (4.0, 0.004)), duration_s=0.3)
        _BASE["dir"] = d
    return _BASE["dir"]


_values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=30),
    st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)


def _paths(d, prefix=()):
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


@st.composite
def yaml_mutation(draw, exp):
    kind = draw(st.sampled_from(["replace", "drop", "add", "bytes", "cut"]))
    paths = _paths(exp)
    if kind in ("replace", "drop", "add"):
        path = draw(st.sampled_from(paths))
        return kind, path, draw(_values)
    return kind, draw(st.integers(0, 2000)), draw(st.binary(min_size=1, max_size=8))


@st.composite
def csv_mutation(draw):
    kind = draw(st.sampled_from(["drop_rows", "dup_rows", "cut", "field", "bytes", "scale"]))
    return (kind, draw(st.integers(0, 700)), draw(st.integers(1, 50)), draw(st.text(max_size=12)),
            draw(st.binary(min_size=1, max_size=6)), draw(st.sampled_from([0.0, -1.0, 1e-3, 1e3, 1e12, math.nan])))


def _apply_yaml(path: Path, m):
    kind = m[0]
    if kind in ("bytes", "cut"):
        raw = path.read_bytes()
        pos = m[1] % (len(raw) + 1)
        path.write_bytes(raw[:pos] + m[2] + raw[pos:] if kind == "bytes" else raw[:pos])
        return
    exp = yaml.safe_load(path.read_text())
    *head, last = m[1]
    node = exp
    for k in head:
        node = node[k]
    if kind == "replace":
        node[last] = m[2]
    elif kind == "drop":
        del node[last]
    elif isinstance(node, dict):
        node[f"extra_{last}"] = m[2]
    else:
        node.append(m[2])
    path.write_text(yaml.safe_dump(exp, allow_unicode=True))


def _apply_csv(path: Path, m):
    kind, a, n, text, raw_bytes, factor = m
    lines = path.read_text().split("\n")
    i = a % len(lines)
    if kind == "drop_rows":
        del lines[i:i + n]
    elif kind == "dup_rows":
        lines[i:i] = lines[i:i + n]
    elif kind == "cut":
        lines = lines[:i]
    elif kind == "field":
        parts = lines[i].split(",")
        parts[n % len(parts)] = text
        lines[i] = ",".join(parts)
    elif kind == "scale":
        col = n % 6
        for k in range(1, len(lines)):
            parts = lines[k].split(",")
            if len(parts) == 6:
                parts[col] = repr(float(parts[col]) * factor)
                lines[k] = ",".join(parts)
    if kind == "bytes":
        data = "\n".join(lines).encode()
        pos = (a * 37) % (len(data) + 1)
        path.write_bytes(data[:pos] + raw_bytes + data[pos:])
    else:
        path.write_text("\n".join(lines))


def _tree(root: Path, skip: Path):
    out = {}
    for dirpath, dirnames, files in os.walk(root):
        if Path(dirpath) == skip or skip in Path(dirpath).parents:
            continue
        for f in files + dirnames:
            p = Path(dirpath) / f
            if p == skip:
                continue
            st_ = p.lstat()
            out[str(p)] = (st_.st_size, st_.st_mtime_ns)
    return out


def _check_one(ymut, cmut, which_csv):
    root = Path(tempfile.mkdtemp(prefix="cosim-fuzz-"))
    cwd = os.getcwd()
    try:
        ds = root / "ds"
        shutil.copytree(_base(), ds)
        if ymut is not None:
            _apply_yaml(ds / "experiment.yaml", ymut)
        if cmut is not None:
            csvs = sorted(ds.glob("*.csv"))
            _apply_csv(csvs[which_csv % len(csvs)], cmut)
        out = root / "out"
        out.mkdir()
        before = _tree(root, out)
        os.chdir(root)
        tracemalloc.start()
        try:
            code = main(["diagnose", str(ds), "--json", str(out / "d.json"), "--report", str(out / "rep"), "--quiet"])
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
            os.chdir(cwd)
        assert code in (0, 1, 2)
        assert peak < MAX_HEAP_BYTES, peak
        assert _tree(root, out) == before  # nothing written or changed outside out/
        if code == 0:
            assert (out / "d.json").stat().st_size > 0
    finally:
        os.chdir(cwd)
        shutil.rmtree(root, ignore_errors=True)


_EXP = None


def _exp():
    global _EXP
    if _EXP is None:
        _EXP = yaml.safe_load((_base() / "experiment.yaml").read_text())
    return _EXP


def _fuzz(max_examples):
    quick = max_examples <= 10  # the default suite: fixed examples, no shrinking (~2 s each)
    phases = [Phase.explicit, Phase.generate] if quick else list(Phase)
    @settings(max_examples=max_examples, deadline=None, derandomize=quick, phases=phases, database=None if quick else
              settings.default.database, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(data=st.data())
    def run(data):
        ymut = data.draw(st.one_of(st.none(), yaml_mutation(_exp())))
        cmut = data.draw(st.one_of(st.none(), csv_mutation())) if ymut is not None else data.draw(csv_mutation())
        _check_one(ymut, cmut, data.draw(st.integers(0, 1)))

    run()


def test_fuzz_dataset_files_default():
    _fuzz(4)


@pytest.mark.slow
def test_fuzz_dataset_files_long():
    _fuzz(300)

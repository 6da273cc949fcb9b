"""The master's overhead cuts against the plain paths they replace (each test runs both).

* the feedthrough refresh skipped where it cannot change anything: the same rows, bit for
  bit, as the full refresh (``Core.skip_redundant_refresh = False``), and fewer input writes
  only where the skip applies;
* rows handed to observers in blocks: the same values, the same stop and the same
  recording as observers taking single rows; port residuals computed per block equal the
  per-step ones bit for bit;
* the garbage collector frozen only during the loop.
"""
from __future__ import annotations

import gc
import math

import numpy as np
import pytest

from cosim.core import Core
from cosim.errors import UnitError
from cosim.master import Master
from cosim.observers import Breakdowns, InterfaceEnergy, MemoryRecorder, Recorder, read_recording
from cosim.observers.base import Observer
from cosim.units.base import UnitBase, VariableInfo
from cosim_analytic import build_system


class _CountSets:
    """Wraps a unit's compiled setter to count the writes."""

    def __init__(self, unit):
        self.n = 0
        make = unit.make_setter

        def counting(names):
            setter = make(names)

            def s(values):
                self.n += 1
                setter(values)

            return s

        unit.make_setter = counting


def _rows(algorithm, extrapolation, *, skip, monkeypatch, **kw):
    monkeypatch.setattr(Core, "skip_redundant_refresh", skip)
    system, _, mass2 = build_system(coupling="force-displacement")
    sets = _CountSets(mass2)
    rec = MemoryRecorder()
    r = Master(system, algorithm=algorithm, macro_step=2e-3, extrapolation=extrapolation, observers=[rec],
               feedthrough=["mass2"], **kw).run(0.5)
    assert r.ok, r.message
    return rec.rows, sets.n


@pytest.mark.parametrize("generated", [True, False])
def test_refresh_skipped_for_gauss_seidel_constant_gives_the_same_bits(monkeypatch, generated):
    """mass2 (direct feedthrough) steps after mass1 on mass1's fresh output with constant
    extrapolation: the refresh would set the value it stepped on. Skipped: the same rows as
    with the refresh, and one input write per step instead of two (generated and general path)."""
    from cosim.algorithms import GaussSeidel

    alg = GaussSeidel(order=["mass1", "mass2"])
    if not generated:
        alg.compile = lambda core: None
    full, n_full = _rows(alg, "constant", skip=False, monkeypatch=monkeypatch)
    alg = GaussSeidel(order=["mass1", "mass2"])
    if not generated:
        alg.compile = lambda core: None
    skipped, n_skip = _rows(alg, "constant", skip=True, monkeypatch=monkeypatch)
    assert skipped == full
    steps = 250
    assert n_full - n_skip == steps  # one refresh write per step saved


@pytest.mark.parametrize("algorithm, extrapolation, order", [
    ("gauss-seidel", "linear", ["mass1", "mass2"]),   # step-mean input differs from the end value
    ("gauss-seidel", "constant", ["mass2", "mass1"]),  # mass2 steps first, on mass1's old sample
    ("jacobi", "constant", None),
])
def test_refresh_kept_where_it_changes_the_outputs(monkeypatch, algorithm, extrapolation, order):
    """Where the refresh is not redundant it still happens: the same rows and the same number of
    input writes with the skip enabled as with it disabled (and the refresh does change them)."""
    from cosim.algorithms import GaussSeidel, Jacobi

    def alg():
        return GaussSeidel(order=order) if algorithm == "gauss-seidel" else Jacobi()

    full, n_full = _rows(alg(), extrapolation, skip=False, monkeypatch=monkeypatch)
    kept, n_kept = _rows(alg(), extrapolation, skip=True, monkeypatch=monkeypatch)
    assert kept == full and n_kept == n_full
    system, _, _ = build_system(coupling="force-displacement")
    rec = MemoryRecorder()
    Master(system, algorithm=alg(), macro_step=2e-3, extrapolation=extrapolation, observers=[rec]).run(0.5)
    assert rec.rows != full  # without the refresh the outputs differ: the refresh matters here


def test_refresh_kept_with_an_energy_correction_on_the_inputs(monkeypatch):
    """A correction term on the feedthrough unit's inputs makes its stepped inputs differ from the
    refreshed ones: not skipped (same writes with the skip enabled as without)."""
    from cosim.algorithms import EnergyCorrection, GaussSeidel

    def run(skip):
        monkeypatch.setattr(Core, "skip_redundant_refresh", skip)
        system, _, mass2 = build_system()
        sets = _CountSets(mass2)
        rec = MemoryRecorder()
        Master(system, algorithm=GaussSeidel(order=["mass1", "mass2"]), macro_step=2e-3, feedthrough=["mass2"],
               correction=EnergyCorrection(mode="signal"), observers=[rec]).run(0.3)
        return rec.rows, sets.n

    assert run(True) == run(False)


class _Trip:
    """Stops the run (UnitError at that row's time) when |mass1.velocity| first exceeds a limit."""

    def __init__(self, limit):
        self.limit, self.i = limit, -1

    def start(self, info):
        self.i = info.columns.index("mass1.velocity")

    def finish(self, result):
        pass


class _RowTrip(_Trip):
    def observe(self, n, t, row):
        if abs(row[self.i]) > self.limit:
            raise UnitError("tripped", unit="watch", time=t)


class _BlockTrip(_Trip):
    def observe_block(self, rows):
        hit = np.flatnonzero(np.abs(rows[:, self.i]) > self.limit)
        if len(hit):
            raise UnitError("tripped", unit="watch", time=float(rows[hit[0], 0]))


def _tripped_run(watch, tmp_path, name, block_rows=64):
    system, _, _ = build_system()
    path = tmp_path / f"{name}.parquet"
    after = MemoryRecorder()
    r = Master(system, macro_step=1e-3, observers=[watch, Recorder(path, flush_every=100), after],
               block_rows=block_rows).run(2.0)
    return r, read_recording(path), after.rows


def test_a_block_observer_stops_the_run_where_a_row_observer_would(tmp_path):
    """Both stop at the same row: same status, steps, end time, and the observers listed after
    the tripping one received the same rows (those before the tripping row)."""
    limit = 0.2
    r_row, rec_row, mem_row = _tripped_run(_RowTrip(limit), tmp_path, "row")
    r_blk, rec_blk, mem_blk = _tripped_run(_BlockTrip(limit), tmp_path, "blk")
    assert r_row.status == r_blk.status == "stopped"
    assert 0 < r_blk.steps < 2000
    assert (r_blk.steps, r_blk.end_time_s) == (r_row.steps, r_row.end_time_s)
    assert mem_blk == mem_row and len(mem_blk) == r_blk.steps + 1
    assert rec_blk.equals(rec_row) and len(rec_blk) == r_blk.steps + 1
    assert (rec_blk["mass1.velocity"].abs() <= limit).all()  # every row handed on is before the trip


@pytest.mark.parametrize("correction", [None, "signal"])
def test_port_residuals_per_block_equal_the_per_step_ones(correction):
    """Without a per-row observer (and no correction applied) the energy columns are computed
    per block from the recorded columns: the same bits as the per-step computation, which a
    per-row observer forces."""
    from cosim.algorithms import EnergyCorrection

    def run(extra, block_rows):
        system, _, _ = build_system()
        rec, en = MemoryRecorder(), InterfaceEnergy()
        kw = {"correction": EnergyCorrection(mode=correction)} if correction else {"measure_energy": True}
        r = Master(system, macro_step=2e-3, extrapolation="linear", observers=[rec, en, *extra],
                   block_rows=block_rows, **kw).run(1.0)
        assert r.ok
        cols = [i for i, c in enumerate(rec.columns) if c.startswith("energy[")]
        return [[row[i] for i in cols] for row in rec.rows], en.summary()

    per_step, s1 = run([_NoopRows()], 256)
    per_block, s2 = run([], 37)  # blocks that do not divide the run
    assert per_block == per_step and s1 == s2
    assert any(v[1] != 0.0 for v in per_block)  # a residual was there to compare


class _Stops(UnitBase):
    """Outputs an end_stop sequence (Integer) and a Boolean flag; no inputs."""

    def __init__(self, seq):
        self.name, self.seq, self._k = "hyd", seq, 0

    def variables(self):
        return {"cylinder[1].end_stop": VariableInfo("cylinder[1].end_stop", "output", "Integer"),
                "flag": VariableInfo("flag", "output", "Boolean"),
                "x": VariableInfo("x", "output", "Real")}

    def set(self, values):
        pass

    def get(self, names):
        v = self.seq[min(self._k, len(self.seq) - 1)]
        vals = {"cylinder[1].end_stop": v, "flag": v != 0, "x": 0.5 * v + 0.25}
        return [vals[n] for n in names]

    def step(self, t, h):
        self._k += 1


SEQ = [0, 0, 1, 1, 1, 0, -1, -1, 0, 0, 1, 0, 0, 0, -1] * 7


class _RowOnly:
    """An observer seen without its block method: the master hands it single rows."""

    def __init__(self, inner):
        self.inner = inner

    def needs(self, available):
        return self.inner.needs(available)

    def start(self, info):
        self.inner.start(info)

    def observe(self, n, t, row):
        self.inner.observe(n, t, row)

    def finish(self, result):
        self.inner.finish(result)


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_blocks_and_rows_give_the_same_events_recording_and_types(tmp_path, fmt):
    """Breakdowns, the recorder (parquet and csv) and the in-memory recorder give the same
    results from blocks (of a size that does not divide the run) as from single rows; Integer
    columns come back as ints, Boolean ones as bools."""
    out = {}
    for mode in ("rows", "blocks"):
        brk = Breakdowns(columns={1: "hyd.cylinder[1].end_stop"})
        rec = Recorder(tmp_path / f"{mode}.{fmt}", flush_every=16)
        mem = MemoryRecorder()
        obs = [brk, rec, mem] if mode == "blocks" else [_RowOnly(brk), _RowOnly(rec), _RowOnly(mem)]
        r = Master(_system(), macro_step=1e-2, observers=obs, block_rows=7).run(1.0)
        assert r.ok
        out[mode] = (brk.events, read_recording(tmp_path / f"{mode}.{fmt}"), mem.rows)
    (ev_r, df_r, m_r), (ev_b, df_b, m_b) = out["rows"], out["blocks"]
    seen = SEQ[:101]  # rows at t0 and after each of the 100 steps
    entered = [k for k in range(len(seen)) if seen[k] != (seen[k - 1] if k else 0) and seen[k] != 0]
    assert ev_b == ev_r and [e["start_s"] for e in ev_b] == pytest.approx([k * 1e-2 for k in entered])
    assert [e["stop"] for e in ev_b[:3]] == ["top", "bottom", "top"]
    assert df_b.equals(df_r) and list(df_b.dtypes.astype(str)) == list(df_r.dtypes.astype(str))
    assert m_b == m_r
    row = m_b[3]
    assert type(row[1]) is float and type(row[2]) is int and type(row[3]) is bool  # x, end_stop, flag


def _system():
    from cosim.master import System

    return System(units=[_Stops(SEQ)])


def test_a_stream_cut_short_still_reads(tmp_path):
    """A hard crash leaves the recorder's stream without its end (and possibly a torn last
    batch): read_recording returns every complete batch before the cut."""
    from cosim.master import RunInfo

    rec = Recorder(tmp_path / "ts.parquet", flush_every=100)
    rec.start(RunInfo(columns=["time", "x"], start_time_s=0.0, macro_step_s=1e-3, n_steps=250, variables={}, ports=[]))
    rows = np.array([[n * 1e-3, float(n)] for n in range(250)])
    rec.observe_block(rows)  # two batches of 100 written, 50 kept
    stream = tmp_path / "ts.parts" / "rows.arrows"
    data = stream.read_bytes()
    stream.write_bytes(data + data[-100:])  # a torn tail after the complete batches
    df = read_recording(tmp_path / "ts.parquet")
    assert list(df["x"]) == [float(n) for n in range(200)]


def test_parquet_is_written_in_row_groups_as_the_rows_come(tmp_path):
    """The recorder encodes its parquet file as the rows come, a row group per ROW_GROUP_ROWS
    rows or a little more (whole chunks), beside the stream a crash would leave; finish adds
    the last rows and moves it into place. Read back: every row given, each column of its type."""
    import pyarrow.parquet as pq

    from cosim.master import RunInfo
    from cosim.observers.recorder import ROW_GROUP_ROWS

    cols = ["time", "u.x", "u.stop", "u.flag"]
    types = {"u.x": VariableInfo("x", "output"), "u.stop": VariableInfo("stop", "output", type="Integer"),
             "u.flag": VariableInfo("flag", "output", type="Boolean")}
    rec = Recorder(tmp_path / "ts.parquet", flush_every=1000)
    rec.start(RunInfo(columns=cols, start_time_s=0.0, macro_step_s=1e-3, n_steps=20000, variables=types, ports=[]))
    rng = np.random.default_rng(5)
    n = 2 * ROW_GROUP_ROWS + 3001
    data = np.column_stack([np.arange(n) * 1e-3, rng.standard_normal(n), rng.integers(-1, 2, n),
                            rng.integers(0, 2, n)]).astype(float)
    at = 0
    while at < n:
        k = int(rng.integers(1, 3000))
        rec.observe_block(data[at:at + k])
        at += k
    parts = tmp_path / "ts.parts"
    assert (parts / "rows.parquet.tmp").stat().st_size > 100_000  # two row groups encoded already
    assert len(read_recording(tmp_path / "ts.parquet")) >= n - 1000  # a crash now keeps the stream
    rec.finish(None)
    assert not parts.exists()
    f = pq.ParquetFile(tmp_path / "ts.parquet")
    sizes = [f.metadata.row_group(i).num_rows for i in range(f.num_row_groups)]
    assert sum(sizes) == n and len(sizes) == 3
    assert all(ROW_GROUP_ROWS <= s < ROW_GROUP_ROWS + 1000 for s in sizes[:-1])
    df = read_recording(tmp_path / "ts.parquet")
    assert list(df.dtypes.astype(str)) == ["float64", "float64", "int64", "bool"]
    assert np.array_equal(df.to_numpy(dtype=float), data)


def test_divergence_watch_trips_at_the_first_bad_row_of_a_block():
    """DivergenceWatch on blocks: the first non-finite or over-limit row trips it, with the
    column's name and that row's time; columns NaN from the start are not watched."""
    from cosim.master import RunInfo
    from cosim.run import DivergenceWatch

    cols = ["time", "chassis.hull.az", "chassis.hull.pitch", "chassis.track.tension", "hyd.p"]
    w = DivergenceWatch()
    w.start(RunInfo(columns=cols, start_time_s=0.0, macro_step_s=1.0, n_steps=9, variables={}, ports=[]))
    good = np.array([[0.0, 1.0, 0.0, math.nan, 1.0], [1.0, 2.0, 0.1, math.nan, 2.0]])
    w.observe_block(good)
    bad = np.array([[2.0, 3.0, 0.1, math.nan, 3.0], [3.0, 4.0, 0.1, math.nan, math.inf], [4.0, 2e3, 0.1, 1.0, 1.0]])
    with pytest.raises(UnitError, match="hyd.p") as exc:
        w.observe_block(bad)
    assert exc.value.time == 3.0
    w2 = DivergenceWatch()
    w2.start(RunInfo(columns=cols, start_time_s=0.0, macro_step_s=1.0, n_steps=9, variables={}, ports=[]))
    w2.observe_block(good)
    with pytest.raises(UnitError, match=r"\|chassis.hull.az\| = 2e\+03") as exc:
        w2.observe_block(bad[[0, 2]])
    assert exc.value.time == 4.0


def test_gc_is_frozen_only_during_the_loop():
    """The master freezes the collector's generations for the loop and thaws them after, also
    when a unit fails."""
    seen = []

    class Peek(Observer):
        def observe_block(self, rows):
            seen.append(gc.get_freeze_count())

    assert gc.get_freeze_count() == 0
    system, _, _ = build_system()
    assert Master(system, macro_step=1e-3, observers=[Peek()]).run(0.5).ok
    system, _, _ = build_system(mass2_fail_at_time_s=0.2)
    assert Master(system, macro_step=1e-3, observers=[Peek()]).run(0.5).status == "stopped"
    assert seen and max(seen) > 0
    assert gc.get_freeze_count() == 0


class _NoopRows:
    """A single-row observer: its presence makes the master compute the ports every step."""

    def start(self, info):
        pass

    def observe(self, n, t, row):
        pass

    def finish(self, result):
        pass


def test_shipped_trapezoid_with_the_skip_equals_the_full_refresh(monkeypatch):
    """The shipped trapezoid at gauss-seidel/constant 0.5 ms (the FMU's feedthrough refreshed, 0.4 s):
    with the redundant refresh skipped and its 7 ports computed per block, every recorded
    column, the ride metric and the ports' energy are the same bits as with the full refresh
    and the ports computed every step."""
    from pathlib import Path

    from cosim.commands.run import apply_sets
    from cosim.run import run_scenario
    from cosim.scenario import load_scenario

    sc = apply_sets(load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "trapezoid.yaml"),
                    ["master.end_time_s=0.4", "outputs.ride_window_s=[0.0, null]",
                     "master.algorithm={type: gauss-seidel}", "master.macro_step_s=5e-4", "master.feedthrough=auto",
                     "master.compiled_loop=false"])  # the Python path's refresh skip (the compiled loop: test_compiled.py)
    assert sc.master.algorithm.type == "gauss-seidel" and sc.master.extrapolation == "constant"
    from cosim.run import build_units

    got, writes = {}, {}
    for skip in (False, True):
        monkeypatch.setattr(Core, "skip_redundant_refresh", skip)
        units = build_units(sc)
        sets = _CountSets(units["hydraulics"])
        try:
            s = run_scenario(sc, None, units=units, plots=False, keep_series=True,
                             observers=[] if skip else [_NoopRows()])
        finally:
            for u in units.values():
                u.terminate()
        assert s.ok, s.message
        got[skip], writes[skip] = s, sets.n
    assert writes[False] - writes[True] == 800  # the FMU's inputs written once a step, not twice
    a, b = got[False], got[True]
    assert a.series.keys() == b.series.keys() and len(a.series["time"]) == 801
    for k in a.series:
        assert np.array_equal(np.asarray(a.series[k], dtype=float), np.asarray(b.series[k], dtype=float),
                              equal_nan=True), k
    assert a.EF == b.EF and not math.isnan(a.EF)
    assert a.energy == b.energy and len(a.energy) == 7 and any(p["peak_abs_step_J"] > 0 for p in a.energy.values())

"""The compiled coupling loop (cosim.algorithms.compiled) against the Python path.

Checks against: the master's Python path, a separately written implementation of the same
algorithms (cosim.algorithms.adaptive / stepping through cosim.core, the FMU stepped
through FMI by pythonfmu, the chassis through its do_step): every row of every column,
the adaptive controller's counts and the ride metric must be the same bits. Also: the
FMU's state handed over and back by FMI state serialization (its outputs through FMI
afterwards equal the kernel's), failures inside the loop (rows kept, the error names the
unit and time), Ctrl-C between blocks, and why a run is not compiled.
"""
from __future__ import annotations

import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from cosim.commands.run import apply_sets
from cosim.observers.base import Observer
from cosim.run import build_units, run_scenario
from cosim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


class _AllRows:
    """Every row the master hands on, in blocks (a block observer, so it allows the compiled loop)."""

    def start(self, info):
        self.columns = list(info.columns)
        self.blocks = []

    def observe_block(self, rows):
        self.blocks.append(np.array(rows))

    def finish(self, result):
        self.result = result

    @property
    def rows(self) -> np.ndarray:
        return np.vstack(self.blocks)


def _run(name: str, sets: list[str], compiled: bool, observers=()):
    sc = apply_sets(load_scenario(SCENARIOS / name), [*sets, f"master.compiled_loop={str(compiled).lower()}"])
    rec = _AllRows()
    s = run_scenario(sc, None, plots=False, observers=[rec, *observers])
    return s, rec


def _same_run(name: str, sets: list[str]) -> tuple:
    (s0, r0), (s1, r1) = (_run(name, sets, c) for c in (False, True))
    assert s0.ok and s1.ok, (s0.message, s1.message)
    assert r0.result.algorithm["compiled_loop"] is False
    assert r1.result.algorithm["compiled_loop"] is True, r1.result.algorithm
    assert r0.columns == r1.columns
    a, b = r0.rows, r1.rows
    assert a.shape == b.shape and a.shape[0] > 100
    bad = [c for j, c in enumerate(r0.columns) if not np.array_equal(a[:, j], b[:, j], equal_nan=True)]
    assert not bad, f"columns differ: {bad[:5]}"
    drop = ("compiled_loop", "compiled_loop_not_used")
    assert ({k: v for k, v in r0.result.algorithm.items() if k not in drop}
            == {k: v for k, v in r1.result.algorithm.items() if k not in drop})
    assert s0.steps == s1.steps and (s0.EF == s1.EF or (math.isnan(s0.EF) and math.isnan(s1.EF)))
    return s1, r1


def test_adaptive_band_rows_are_the_python_paths_bits():
    """The shipped trapezoid (adaptive gauss-seidel/misfit, band) over its first 0.6 s: steps
    tried, rejected and forced at the start, the energy ports measured every step."""
    s, rec = _same_run("trapezoid.yaml", ["master.end_time_s=0.6", "outputs.ride_window_s=[0.0, null]"])
    alg = rec.result.algorithm
    assert alg["rejected"] > 0 and alg["forced"] > 0 and alg["largest_step_s"] > alg["smallest_step_s"]
    assert any(c.startswith("energy[") for c in rec.columns)
    assert not math.isnan(s.EF)


def test_fixed_gauss_seidel_with_an_event_is_the_python_paths_bits():
    """Fixed gauss-seidel (1 ms, constant) across a mode switch at 2.0 s: the valve commands
    written into the compiled loop's inputs at the event's step, as the master writes them."""
    s, rec = _same_run("mode-switch.yaml", ["master.end_time_s=2.2", "master.extrapolation=constant"])
    cols = rec.columns
    j = cols.index("hydraulics.valve_a.command")
    t = rec.rows[:, 0]
    assert np.all(rec.rows[t < 2.0 - 1e-9, j] == 0.0) and np.all(rec.rows[t > 2.0 + 1e-9, j] == 1.0)


def test_fixed_gauss_seidel_with_substeps_is_the_python_paths_bits():
    """The rail scenario (gauss-seidel 0.5 ms, chassis 0.25 ms) with the FMU stepped in two 0.25 ms sub-steps (its step_s)."""
    _same_run("rail.yaml", ["master.end_time_s=0.5", "units.hydraulics.step_s=2.5e-4"])


def test_adaptive_chain_rows_are_the_python_paths_bits():
    """The numba chain track under the adaptive step (0.25 s)."""
    _same_run("trapezoid.yaml", ["master.end_time_s=0.25", "units.chassis.track=chain"])


@pytest.mark.parametrize(("sets", "why"), [
    (["master.extrapolation=linear", "master.algorithm=gauss-seidel", "master.macro_step_s=5e-4"],
     "extrapolation is not constant"),
    (["master.energy_correction=true", "master.algorithm=gauss-seidel", "master.macro_step_s=5e-4"],
     "an energy correction is applied"),
    (["master.algorithm=jacobi", "master.macro_step_s=5e-4"], "the algorithm has no compiled form"),
    (["master.algorithm={type: adaptive, coupling: linear-implicit, max_step_s: 1.0e-3}"],
     "the algorithm has no compiled form"),
    (["master.compiled_loop=false"], "off"),
])
def test_a_run_not_compiled_says_why(sets, why):
    sc = apply_sets(load_scenario(SCENARIOS / "trapezoid.yaml"), ["master.end_time_s=0.01", *sets])
    rec = _AllRows()
    s = run_scenario(sc, None, plots=False, observers=[rec])
    assert s.ok, s.message
    alg = rec.result.algorithm
    assert alg["compiled_loop"] is False and alg["compiled_loop_not_used"].startswith(why), alg


def test_a_single_row_observer_keeps_the_python_path():
    class Rows:
        def start(self, info):
            self.n = 0

        def observe(self, n, t, row):
            self.n += 1

        def finish(self, result):
            self.result = result

    ob = Rows()
    sc = apply_sets(load_scenario(SCENARIOS / "trapezoid.yaml"), ["master.end_time_s=0.01"])
    s = run_scenario(sc, None, plots=False, observers=[ob])
    assert s.ok and ob.n == s.steps + 1
    assert ob.result.algorithm["compiled_loop"] is False
    assert "single-row observer" in ob.result.algorithm["compiled_loop_not_used"]


def test_fmu_state_goes_to_the_kernel_and_back_by_fmi_serialization():
    """The FMU's arrays taken by compiled_kernel, stepped by the kernel, committed back: the
    FMU's own outputs (read through FMI) are then the kernel's, and one more step through
    FMI's doStep gives what one more kernel step gives."""
    import importlib

    sc = load_scenario(SCENARIOS / "trapezoid.yaml")
    units = build_units(sc)
    fmu = units["hydraulics"]
    try:
        fmu.setup(0.0)
        fmu.set({"cylinder[2].displacement": 0.0195, "cylinder[2].velocity": 0.01})
        fmu.initialize()
        k = fmu.compiled_kernel()
        assert k is not None and k.module.endswith(".kernel")
        mod = importlib.import_module(k.module)
        x = k.input_slots["cylinder[2].displacement"]
        for n in range(20):
            k.inputs[x] = 0.0195 + 1e-4 * n
            assert mod.kstep(k.state, k.fpar, k.ipar, k.inputs, 5e-4, n * 5e-4) == 0
        k.commit(20 * 5e-4)
        names = ["cylinder[2].force", "cylinder[2].p_oil", "line.pressure", "oil.volume_total"]
        y = np.zeros(k.n_outputs)
        mod.kout(k.state, k.fpar, k.ipar, k.inputs, y)
        assert fmu.get(names) == [float(y[k.output_slots[n]]) for n in names]
        fmu.step(0.01, 5e-4)
        assert mod.kstep(k.state, k.fpar, k.ipar, k.inputs, 5e-4, 0.01) == 0
        mod.kout(k.state, k.fpar, k.ipar, k.inputs, y)
        assert fmu.get(names) == [float(y[k.output_slots[n]]) for n in names]
    finally:
        for u in units.values():
            u.terminate()


def _failing(monkeypatch, mode: int, at_ms: int) -> None:
    """The FMU's kernel replaced by tests/cosim/cosim_failing_kernel.py (mode, from at_ms)."""
    from cosim.units.fmu import FMUUnit

    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    real = FMUUnit.compiled_kernel

    def kernel(self):
        k = real(self)
        k.module = "cosim_failing_kernel"
        k.ipar = np.array([mode, at_ms], dtype=np.int64)
        k.files = (*k.files, Path(__file__).parent / "cosim_failing_kernel.py")
        return k

    monkeypatch.setattr(FMUUnit, "compiled_kernel", kernel)


def test_a_failing_step_stops_the_run_with_the_rows_before_it(monkeypatch, tmp_path):
    _failing(monkeypatch, 1, 300)
    sc = apply_sets(load_scenario(SCENARIOS / "step.yaml"), ["master.end_time_s=1.0"])
    rec = _AllRows()
    s = run_scenario(sc, tmp_path / "o", plots=False, observers=[rec])
    assert s.status == "failed" and rec.result.status == "stopped"
    assert rec.result.algorithm["compiled_loop"] is True
    assert "hydraulics" in s.message and "t = 0.3 s" in s.message and "did not converge" in s.message, s.message
    t = rec.rows[:, 0]
    assert t[-1] == pytest.approx(0.3) and len(t) == 601  # t0 and the 600 steps before the failing one
    assert s.steps == 600 and s.simulated_time_s == pytest.approx(0.3)
    import pyarrow.parquet as pq

    assert pq.read_table(tmp_path / "o" / "timeseries.parquet").num_rows == 601  # the recording kept them


def test_a_non_finite_force_stops_the_run_naming_the_input(monkeypatch):
    """A NaN force reaching the chassis (its input check, the Python path's ChassisUnit setter)
    stops the run: status stopped, the chassis and the input named, the rows up to the NaN kept
    (without the divergence watch of run_scenario, which would report the NaN row first)."""
    from cosim.master import Master, System
    from cosim.scenario import assemble

    _failing(monkeypatch, 2, 200)
    sc = apply_sets(load_scenario(SCENARIOS / "step.yaml"), ["master.end_time_s=1.0"])
    asm = assemble(sc, build_units(sc))
    try:
        rec = _AllRows()
        m = sc.master
        master = Master(System(units=list(asm.units.values()), connections=asm.connections()),
                        macro_step=m.macro_step_s, algorithm=m.algorithm.build(sc.stepping_order()),
                        observers=[rec], events=asm.events(), substeps=asm.substeps, feedthrough=m.feedthrough)
        res = master.run(1.0)
    finally:
        asm.terminate()
    assert res.algorithm["compiled_loop"] is True
    assert res.status == "stopped" and "chassis" in res.message and "cylinder[1].force" in res.message, res.message
    t = rec.rows[:, 0]
    assert t[-1] == pytest.approx(0.2005) and res.steps == 401 and res.end_time_s == pytest.approx(0.2005)
    force = rec.rows[:, rec.columns.index("hydraulics.cylinder[1].force")]
    assert np.isnan(force[-1]) and np.all(np.isfinite(force[:-1]))


def test_ctrl_c_in_the_compiled_loop_ends_the_run_interrupted_after_its_block():
    """A SIGINT during the loop (sent by an observer at 0.5 s) becomes a pending interrupt, raised
    by StepBoundary after the chunk the loop was computing then: status interrupted, every row
    computed kept. The observers take the blocks on their own thread, up to three chunks
    behind the loop (one being delivered, two waiting)."""
    from cosim.interrupts import StepBoundary, handle_interrupts

    class KillAt(Observer):
        def start(self, info):
            self.sent = False

        def observe_block(self, rows):
            if not self.sent and rows[-1, 0] >= 0.5:
                self.sent = True
                os.kill(os.getpid(), signal.SIGINT)

    with handle_interrupts():
        s, rec = _run("trapezoid.yaml", ["master.end_time_s=12.0"], True, observers=[KillAt(), StepBoundary()])
    assert s.status == "interrupted" and rec.result.algorithm["compiled_loop"] is True
    t = rec.rows[:, 0]
    # the block the signal came in and at most the three chunks after it (2048 steps of <= 1 ms)
    assert 0.5 <= t[-1] < 0.5 + 4 * 2048 * 1e-3
    assert np.all(np.diff(t) > 0)
    assert rec.result.end_time_s == pytest.approx(t[-1])


def test_an_observer_stopping_the_compiled_loop_leaves_it_at_the_end_of_that_block():
    """The block observers run on their own thread while the loop computes ahead; when one of
    them stops the run (a UnitError at 1 s), the loop is put back to the end of the block it
    stopped in, as if nothing had been computed after it: the controller's step count is the
    rows an observer listed before it received, and no row after that block reaches anyone."""
    from cosim.errors import UnitError

    class StopAt(Observer):
        def observe_block(self, rows):
            hit = np.nonzero(rows[:, 0] >= 1.0)[0]
            if len(hit):
                raise UnitError("stopped by the test", unit="test", time=float(rows[hit[0], 0]))

    after = _AllRows()
    s, rec = _run("trapezoid.yaml", ["master.end_time_s=12.0"], True, observers=[StopAt(), after])
    assert rec.result.status == "stopped" and "stopped by the test" in s.message, s.message
    assert rec.result.algorithm["compiled_loop"] is True
    t = rec.rows[:, 0]
    assert 1.0 <= t[-1] < 1.0 + 2048 * 1e-3  # the whole block the stop came in
    assert rec.result.algorithm["steps"] == len(t) - 1  # the t0 row is no step
    stop = t[t >= 1.0][0]
    assert np.array_equal(after.rows[:, 0], t[t < stop])  # after it: the rows before the stop's
    assert rec.result.end_time_s == stop and s.steps == len(after.rows) - 1


def test_the_switch_interval_is_the_users_again_after_compiled_runs_on_two_threads():
    """The observers' thread shortens Python's thread switch interval while a compiled loop
    runs; two runs at once on two threads (a sweep worker's) leave the user's value behind."""
    import sys
    import threading

    before = sys.getswitchinterval()
    sys.setswitchinterval(0.004)
    try:
        seen = []

        class Probe(Observer):
            def observe_block(self, rows):
                seen.append(sys.getswitchinterval())

        results = []
        threads = [threading.Thread(target=lambda: results.append(
            _run("trapezoid.yaml", ["master.end_time_s=1.0"], True, observers=[Probe()])[0])) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert len(results) == 2 and all(s.ok for s in results)
        assert min(seen) == pytest.approx(5e-4)  # while a loop ran
        assert sys.getswitchinterval() == pytest.approx(0.004)
    finally:
        sys.setswitchinterval(before)

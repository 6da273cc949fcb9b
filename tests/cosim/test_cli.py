"""cosim.cli's dispatcher: a command's process imports only that command's module, and
parses exactly as the parser of every command would.

Checks against: the parser built with every module of COMMAND_MODULES (what `cosim
--help` shows), and a fresh interpreter's sys.modules.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli import COMMAND_MODULES, build_parser, command_name, main

ROOT = Path(__file__).resolve().parents[2]


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_command_module_registers_the_command_its_name_names():
    """The fast path picks a module by command_name; a module registering another name
    would leave its command unreachable by it."""
    assert list(_subparsers(build_parser())) == [command_name(m) for m in COMMAND_MODULES]


@pytest.mark.parametrize("module", COMMAND_MODULES)
def test_one_command_parses_as_with_every_command(module: str):
    """The command's own parser (its help: every option, default and choice) is the same
    whether the other commands were registered or not."""
    name = command_name(module)
    alone = _subparsers(build_parser([name]))
    assert list(alone) == [name]
    assert alone[name].format_help() == _subparsers(build_parser())[name].format_help()


def test_a_command_process_imports_no_other_command_module():
    code = ("import sys; from cosim.cli import build_parser; build_parser(['run', 'x.yaml']); "
            "print(' '.join(m for m in sys.modules if m.startswith('cosim.commands.')))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    loaded = set(res.stdout.split())
    assert "cosim.commands.run" in loaded
    assert loaded.isdisjoint(set(COMMAND_MODULES) - {"cosim.commands.run"})


def test_no_or_an_unknown_command_still_lists_every_command(capsys: pytest.CaptureFixture):
    for argv in ([], ["nosuch"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        for m in COMMAND_MODULES:
            assert command_name(m) in err


@pytest.mark.parametrize("user", [None, ("OPENBLAS_NUM_THREADS", "3"), ("OMP_NUM_THREADS", "2")])
def test_entry_runs_blas_on_one_thread_unless_the_user_chose(monkeypatch: pytest.MonkeyPatch, user):
    """The console-script entry sets OPENBLAS_NUM_THREADS=1 before the command runs, and leaves
    a thread count the user gave (OpenBLAS reads OPENBLAS_, GOTO_ then OMP_NUM_THREADS) alone."""
    import os

    import cosim.cli as cli

    for var in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS"):
        monkeypatch.delenv(var, raising=False)  # restored after the test, whatever entry sets
    if user:
        monkeypatch.setenv(*user)
    seen = {}

    def fake_main():
        seen["env"] = {v: os.environ.get(v) for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
        return 0

    def fake_exit(code):
        raise SystemExit(code)

    monkeypatch.setattr(cli, "main", fake_main)
    monkeypatch.setattr(os, "_exit", fake_exit)
    # entry removes the process's FMU extraction folders before leaving: not this test process's
    monkeypatch.delitem(sys.modules, "cosim.units.fmu", raising=False)
    with pytest.raises(SystemExit) as exc:
        cli.entry()
    assert exc.value.code == 0
    want = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": None} if user is None else \
        {"OPENBLAS_NUM_THREADS": None, "OMP_NUM_THREADS": None} | {user[0]: user[1]}
    assert seen["env"] == want


def test_importing_the_cli_loads_no_numpy():
    """entry's BLAS setting must come before numpy loads OpenBLAS: cosim.cli imports no numpy."""
    res = subprocess.run([sys.executable, "-c", "import sys, cosim.cli; print('numpy' in sys.modules)"],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "False", res.stderr

"""`cosim` command line: one dispatcher, each sub-command in its own module.

A command module defines ``register(subparsers)`` which adds its parser and sets
``func`` to a callable taking the parsed args and returning an exit code. Errors of
the project's hierarchy become one message on stderr and their exit code (2 bad input,
1 run failed); nothing else is caught, so a bug still shows its traceback. Ctrl-C and SIGTERM
(what `timeout` and batch schedulers send) stop a run between two macro steps; it keeps
and labels what it computed (status interrupted), exit code 130 (cosim.interrupts).
"""
from __future__ import annotations

import argparse
import importlib
import sys

from cosim.errors import CosimError

__all__ = ["main", "entry", "build_parser", "command_name", "COMMAND_MODULES"]

# Add a module here when its command lands; order is the order in `cosim --help`.
COMMAND_MODULES = [
    "cosim.commands.fmu",
    "cosim.commands.diagnose",
    "cosim.commands.bench",
    "cosim.commands.run",
    "cosim.commands.check",
    "cosim.commands.steps",
    "cosim.commands.schema",
    "cosim.commands.sweep",
    "cosim.commands.sensitivity",
    "cosim.commands.compare",
    "cosim.commands.export_ssp",
]


def command_name(module: str) -> str:
    """The sub-command a module of COMMAND_MODULES registers: its last name, ``_`` as ``-``."""
    return module.rpartition(".")[2].replace("_", "-")


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The `cosim` parser. argv (the arguments to parse): when its first names a command,
    only that command's module is imported and registered (the others' imports cost a run
    ~20-35 ms it does not use); argparse then parses it exactly as with every command."""
    parser = argparse.ArgumentParser(prog="cosim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    chosen = [m for m in COMMAND_MODULES if argv and command_name(m) == argv[0]]
    for name in chosen or COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    # here, not at the top: importing cosim.cli must not load numpy (entry sets its BLAS threads first)
    from cosim.interrupts import handle_interrupts

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        with handle_interrupts():
            return int(args.func(args) or 0)
    except CosimError as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"cosim {args.command}: interrupted", file=sys.stderr)
        return 130


# what OpenBLAS reads for its thread count, in its order
_BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def entry() -> None:
    """Console-script entry: run main, then leave without the native exit handlers.

    A process that loaded pythonfmu FMUs (never unloaded) was seen to abort at exit with
    heap corruption in a shared library's exit handler after a successful run, turning
    exit code 0 into 134. Everything is written and flushed by then, so leave with
    os._exit and the command's own exit code.

    BLAS runs on one thread (OPENBLAS_NUM_THREADS=1, set before numpy loads) unless the user
    chose a number (OPENBLAS_NUM_THREADS, GOTO_NUM_THREADS or OMP_NUM_THREADS set): a
    command's arrays are small (the kernels solve their systems by hand), and starting the
    thread pools of numpy's and scipy's OpenBLAS cost a one-step `cosim run` 0.06-0.14 s of
    its ~1 s (bench/bench_run.py first_macro_step); dask's workers run this way too.
    """
    import os

    if not any(os.environ.get(v) for v in _BLAS_THREAD_VARS):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"
    code = main()
    fmu_units = sys.modules.get("cosim.units.fmu")
    if fmu_units is not None:  # its atexit cleanup would not run: remove extraction folders
        fmu_units._cleanup()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()

"""The package layering of docs/architecture.md ("must not import"), read from the source.

Checks against: the table in docs/architecture.md, restated here. Every ``import`` and
``from ... import`` in every module (module level and inside functions, relative imports
resolved) is collected with ``ast``, so an import hidden in a function counts too; and a
fresh interpreter importing the lower packages must not pull in the higher ones.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# path prefix (relative to the repo) -> top-level packages its modules must not import
RULES = {
    "fmus/physics/": {"cosim", "chassis", "pydantic"},
    "fmus/params.py": {"cosim", "chassis"},
    "fmus/build.py": {"chassis"},
    "fmus/slave/": {"chassis"},
    "fmus/": {"cosim"},
    "chassis/": {"cosim", "fmus"},
    "paramcheck/": {"cosim", "fmus", "chassis"},
}


def _imports(path: Path) -> set[str]:
    """Top-level package names imported anywhere in the module (relative ones resolved)."""
    rel = path.relative_to(ROOT).with_suffix("")
    package = list(rel.parts[:-1])
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                out.add(base[0] if base else (node.module or "").split(".")[0])
            elif node.module:
                out.add(node.module.split(".")[0])
    return out


def _rule(rel: str) -> set[str]:
    banned: set[str] = set()
    for prefix, names in RULES.items():
        if rel.startswith(prefix):
            banned |= names
    return banned


@pytest.mark.parametrize("package", ["fmus", "chassis", "paramcheck"])
def test_lower_packages_import_nothing_above_them(package: str) -> None:
    bad = []
    for path in sorted((ROOT / package).rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        hits = _imports(path) & _rule(rel)
        if hits:
            bad.append(f"{rel} imports {sorted(hits)}")
    assert not bad, "\n".join(bad)


def test_the_rules_see_a_function_level_import(tmp_path: Path) -> None:
    """The checker itself: an import inside a function is found."""
    mod = ROOT / "fmus" / "_layering_probe_tmp.py"
    mod.write_text("def f():\n    from cosim.errors import BadInput\n    return BadInput\n")
    try:
        assert "cosim" in _imports(mod)
    finally:
        mod.unlink()


def test_fresh_interpreter_imports_fmus_and_chassis_without_cosim() -> None:
    code = ("import sys, fmus, fmus.params, fmus.build, fmus.build_fmi3, fmus.chassis_fmu, chassis.params, chassis.road\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'cosim'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip().splitlines()[-1] == "[]"

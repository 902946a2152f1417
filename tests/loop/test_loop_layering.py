"""The loop drives a real arm as well as the simulated one: nothing in `assemblyrl.loop` (nor
the `assemblyrl.pipeline` facade) imports the simulator or PyBullet, directly or through what it
imports."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import assemblyrl

PACKAGE = Path(assemblyrl.__file__).parent
SOURCES = [PACKAGE / "pipeline.py", *sorted((PACKAGE / "loop").rglob("*.py"))]


def test_no_loop_module_imports_the_simulator():
    assert len(SOURCES) > 10
    for path in SOURCES:
        tree = ast.parse(path.read_text())
        imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        sim = [m for m in imported if m.startswith(("assemblyrl.sim", "pybullet", "panda_gym"))]
        assert not sim, f"{path.relative_to(PACKAGE)} imports {sim}"


def test_nor_through_what_it_imports():
    modules = ["assemblyrl.pipeline"] + [
        "assemblyrl."
        + ".".join(p.relative_to(PACKAGE).with_suffix("").parts).removesuffix(".__init__")
        for p in SOURCES[1:]
    ]
    code = (
        f"import sys, importlib; [importlib.import_module(m) for m in {modules!r}]; "
        "print(sorted(m for m in sys.modules if m.startswith(('assemblyrl.sim', 'pybullet'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

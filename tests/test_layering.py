"""The map's import rules (docs/design.md), checked on the source and on what importing loads.

The simulator never imports the loop (`assemblyrl.pipeline`, `assemblyrl.loop`) or an RL
library: the scorer, the cost lab and the fault injector are handed what they need.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import assemblyrl

PACKAGE = Path(assemblyrl.__file__).parent
LOOP = ("assemblyrl.pipeline", "assemblyrl.loop")
RL = ("torch", "stable_baselines3", "sb3_contrib", "ray")


def imported(path: Path) -> set[str]:
    """Every module a file imports, at the top or inside a function (`from a import b`
    counts as both `a` and `a.b`, since `b` may be a module)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def under(name: str, packages: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in packages)


def loaded_by(module_code: str) -> list[str]:
    """The modules in `sys.modules` after running `module_code` in a fresh interpreter."""
    code = f"import json, sys\n{module_code}\nprint(json.dumps(sorted(sys.modules)))"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def test_no_simulator_module_imports_the_loop_or_an_rl_library():
    files = sorted((PACKAGE / "sim").rglob("*.py"))
    assert len(files) > 10
    wrong = {
        str(f.relative_to(PACKAGE)): sorted(n for n in imported(f) if under(n, LOOP + RL))
        for f in files
    }
    assert {f: names for f, names in wrong.items() if names} == {}


def test_importing_the_whole_simulator_loads_no_loop_and_no_rl_library():
    modules = loaded_by(
        "import importlib, pkgutil\n"
        "import assemblyrl.sim as sim\n"
        "for m in pkgutil.walk_packages(sim.__path__, 'assemblyrl.sim.'):\n"
        "    importlib.import_module(m.name)"
    )
    assert "assemblyrl.sim.scorer" in modules and "assemblyrl.sim.lab" in modules
    assert [m for m in modules if under(m, LOOP + RL)] == []

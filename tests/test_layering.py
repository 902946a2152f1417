"""The map's import rules (docs/design.md), checked on the source and on what importing loads.

The simulator never imports the loop (`assemblyrl.pipeline`, `assemblyrl.loop`) or an RL
library: the scorer, the cost lab and the fault injector are handed what they need. The
real-arm backend never imports the simulator: the Gen3's facts live in `assemblyrl.robots`.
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
SIMULATOR = ("assemblyrl.sim", "pybullet", "pybullet_data", "panda_gym")
DOUBLE = Path(__file__).parent / "kortex" / "double"  # Kinova's API as the tests serve it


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


def source(module: str) -> Path | None:
    """The file of one of the package's modules (None: not one, or not a module)."""
    if module != "assemblyrl" and not module.startswith("assemblyrl."):
        return None
    path = PACKAGE.parent.joinpath(*module.split("."))
    for candidate in (path.with_suffix(".py"), path / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def reachable(module: str) -> dict[str, set[str]]:
    """What each of the package's modules that `module` can reach imports, anywhere in its
    source (in functions too, so lazy imports count), with every package on the way."""
    seen: dict[str, set[str]] = {}
    todo = [module]
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for k in range(1, len(parts) + 1):  # importing a.b.c runs a and a.b first
            prefix = ".".join(parts[:k])
            path = source(prefix)
            if path is None or prefix in seen:
                continue
            seen[prefix] = imported(path)
            todo.extend(seen[prefix])
    return seen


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


def test_nothing_the_kortex_backend_can_reach_imports_the_simulator():
    modules = reachable("assemblyrl.backends.kortex")
    assert "assemblyrl.robots.kinova_gen3" in modules  # the Gen3's facts, from their own home
    wrong = {m: sorted(n for n in names if under(n, SIMULATOR)) for m, names in modules.items()}
    assert {m: names for m, names in wrong.items() if names} == {}


def test_the_kortex_backend_connects_to_the_double_without_loading_the_simulator():
    modules = loaded_by(
        f"sys.path.insert(0, {str(DOUBLE)!r})\n"
        "from kortex_api import _device\n"
        "from assemblyrl.backends.kortex import Credentials, KortexManipulator, load_api\n"
        "_device.reset()\n"
        "arm = KortexManipulator('127.0.0.1', Credentials('admin', 'admin'), api=load_api())\n"
        "with arm:\n"
        "    arm.joint_state(), arm.tool_pose()"
    )
    assert "assemblyrl.backends.kortex" in modules and "kortex_api" in modules
    assert [m for m in modules if under(m, SIMULATOR)] == []

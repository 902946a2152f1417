"""The vision stage never imports the simulator, and keeps matplotlib out until it plots."""

from __future__ import annotations

import subprocess
import sys


def test_vision_imports_neither_the_simulator_nor_matplotlib():
    code = (
        "import sys, assemblyrl.vision, assemblyrl.vision.draw, assemblyrl.vision.calibrate; "
        "print(sorted(m for m in ('pybullet', 'panda_gym', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

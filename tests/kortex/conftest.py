"""The Kortex double on the import path (`double/kortex_api`), a fresh arm per test."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

DOUBLE = Path(__file__).parent / "double"


def _forget_kortex() -> None:
    for name in [m for m in sys.modules if m == "kortex_api" or m.startswith("kortex_api.")]:
        del sys.modules[name]


@pytest.fixture
def kortex(monkeypatch):
    """Kinova's API as the double serves it: (the api namespace, the double's arm)."""
    _forget_kortex()
    monkeypatch.syspath_prepend(str(DOUBLE))
    from kortex_api import _device

    from assemblyrl.backends.kortex import load_api

    device = _device.reset()
    yield load_api(), device
    _forget_kortex()

import gc
import signal
import sys

import pybullet
import pytest

from assemblyrl.sim.signals import interrupts_deferred
from assemblyrl.sim.world import Cell


@pytest.fixture(autouse=True)
def python_sigint_handler():
    """Python's own Ctrl-C handler for each test, whatever the shell that started pytest left
    (a background job starts with SIGINT ignored, and the interrupt would never arrive)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_an_interrupt_is_held_until_the_block_ends_then_delivered():
    reached_end = False
    with pytest.raises(KeyboardInterrupt), interrupts_deferred():
        signal.raise_signal(signal.SIGINT)
        reached_end = True
    assert reached_end
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


@pytest.mark.sim
def test_a_cell_interrupted_while_connecting_leaves_no_half_made_client(monkeypatch):
    # Interrupted inside pybullet.connect, a BulletClient has no `_client` yet and its __del__
    # raised ("module 'pybullet' has no attribute '_client'"); held back, the interrupt
    # arrives once the client exists.
    real = pybullet.connect

    def interrupted(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)
        return real(*args, **kwargs)

    unraisable = []
    monkeypatch.setattr(pybullet, "connect", interrupted)
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    with pytest.raises(KeyboardInterrupt):
        Cell()
    monkeypatch.undo()
    gc.collect()
    assert unraisable == []

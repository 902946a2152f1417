"""Hold Ctrl-C and SIGTERM back while a PyBullet client connects.

`pybullet_utils.bullet_client.BulletClient` sets its `_client` only once `pybullet.connect`
returns; interrupted inside it, the half-made client's `__del__` later prints a traceback
("module 'pybullet' has no attribute '_client'") on stderr. Connecting takes milliseconds, so
the signal is held for that long and delivered, with its own handler, right after.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

_HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Delay SIGINT and SIGTERM until the block ends, then deliver them as they came."""
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set handlers (and only it receives signals)
        return
    received: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _: received.append(signum)) for s in _HELD}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(received):
            signal.raise_signal(s)

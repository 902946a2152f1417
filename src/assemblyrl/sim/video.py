"""Animated GIFs of a simulated episode, rendered from a fixed viewpoint."""

from __future__ import annotations

import io

import numpy as np

from assemblyrl.sim.camera import Intrinsics
from assemblyrl.sim.world import Cell


class VideoRecorder:
    """Renders the cell every `every` control steps while attached to its clock."""

    def __init__(self, every: int = 4, width: int = 320, height: int = 240) -> None:
        self.every = every
        self.intrinsics = Intrinsics(width, height, fov_y_deg=45.0)
        self.frames: list[np.ndarray] = []
        self._cell: Cell | None = None

    def attach(self, cell: Cell) -> None:
        self._cell = cell
        self.frames.append(cell.snapshot(self.intrinsics))
        cell.clock.listeners.append(self._on_step)

    def detach(self) -> None:
        """Stop recording (the frames are kept)."""
        if self._cell is not None:
            self._cell.clock.listeners.remove(self._on_step)
            self._cell = None

    def _on_step(self, timestep: int) -> None:
        if timestep % self.every == 0 and self._cell is not None:
            self.frames.append(self._cell.snapshot(self.intrinsics))

    def gif(self) -> bytes:
        """The frames as a looping GIF, in real time."""
        import imageio.v3 as iio

        buffer = io.BytesIO()
        frame_ms = 1000 * self.every / 25  # real time: a frame every `every` 1/25 s steps
        iio.imwrite(buffer, np.stack(self.frames), extension=".gif", duration=frame_ms, loop=0)
        return buffer.getvalue()

"""Rendered test scenes with known block poses in pixels: for vision tests and benchmarks.

Each scene is what the wrist camera sees from the observation pose: 3 to 8 blocks at random
poses, of random colours, under a random light, with Gaussian camera noise added. The truth is
each block's top-face centre and long-axis angle, projected through the camera's own matrices.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assemblyrl.backends.sim import SimManipulator
from assemblyrl.outputs import atomic_write_bytes, atomic_write_json
from assemblyrl.perception import view_move
from assemblyrl.sim.camera import Lighting, project
from assemblyrl.sim.world import Cell, sample_layout
from assemblyrl.types import BlockSpec, Pose
from assemblyrl.vision.corners import wrap_half_turn

#: block colours that differ from the table's grey (the detector works on grey levels)
COLOURS = (
    (0.78, 0.58, 0.34, 1.0),  # wood
    (0.75, 0.15, 0.12, 1.0),  # red
    (0.15, 0.3, 0.75, 1.0),  # blue
    (0.2, 0.55, 0.25, 1.0),  # green
    (0.3, 0.3, 0.3, 1.0),  # dark grey
    (0.5, 0.25, 0.6, 1.0),  # purple
)
PARK = Pose(-0.2, 0.42, 0.0075, 0.0)  # off to the side, out of the camera's view


@dataclass(frozen=True)
class Scene:
    """One rendered image and its truth (pixels; angles in radians, in (-pi/2, pi/2])."""

    rgb: np.ndarray
    centers_px: np.ndarray
    yaws_px: np.ndarray
    noise_sigma: float

    def truth(self):
        """The scene as the detector's accuracy takes it (a BGR image, blocks in pixels)."""
        from assemblyrl.vision.accuracy import TruthScene

        return TruthScene(
            np.ascontiguousarray(self.rgb[..., ::-1]),
            tuple(
                (float(x), float(y), float(a))
                for (x, y), a in zip(self.centers_px, self.yaws_px, strict=True)
            ),
        )


def _truth(cell: Cell, view, poses: list[Pose], spec: BlockSpec):
    top = spec.size[2]
    half = spec.size[0] / 2
    centres = project([(p.x, p.y, top) for p in poses], view, cell.camera)
    ends = project(
        [(p.x + half * math.cos(p.yaw), p.y + half * math.sin(p.yaw), top) for p in poses],
        view,
        cell.camera,
    )
    d = ends - centres
    yaws = np.array([wrap_half_turn(a) for a in np.arctan2(d[:, 1], d[:, 0])])
    return centres, yaws


def render_scenes(count: int, seed: int, max_noise: float = 8.0) -> Iterator[Scene]:
    """`count` random scenes, reproducible from `seed`."""
    rng = np.random.default_rng(seed)
    spec = BlockSpec()
    with Cell() as cell:
        moved = SimManipulator(cell).move(view_move(cell.observation_pose()))
        assert moved.ok, moved.failure
        names = [f"S{i}" for i in range(8)]
        for name in names:
            cell.add_block(name, spec, PARK)
        view = cell.wrist_view()
        for _ in range(count):
            n = int(rng.integers(3, 9))
            poses = sample_layout([spec] * n, cell.layout, rng)
            for i, name in enumerate(names):
                cell.place_block(
                    name, poses[i] if i < n else Pose(PARK.x + 0.08 * i, *PARK.position[1:])
                )
                colour = COLOURS[int(rng.integers(len(COLOURS)))]
                cell.client.changeVisualShape(
                    cell.sim._bodies_idx[f"block:{name}"], -1, rgbaColor=colour
                )
            light = Lighting(
                direction=(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), 1.0),
                ambient=float(rng.uniform(0.45, 0.75)),
                diffuse=float(rng.uniform(0.2, 0.45)),
            )
            rgb = cell.capture_frame(light).rgb.astype(float)
            sigma = float(rng.uniform(0, max_noise))
            rgb = np.clip(rgb + rng.normal(0, sigma, rgb.shape), 0, 255).astype(np.uint8)
            centres, yaws = _truth(cell, view, poses, spec)
            yield Scene(rgb, centres, yaws, sigma)


def write_scenes(scenes, folder: Path) -> Path:
    """Save scenes as PNGs plus `truth.json` (the format `benchmarks/vision_speed.py` reads)."""
    import cv2

    entries = []
    for k, scene in enumerate(scenes):
        name = f"scene-{k:03d}.png"
        atomic_write_bytes(folder / name, cv2.imencode(".png", scene.rgb[..., ::-1])[1].tobytes())
        blocks = [
            {"center_px": [float(x), float(y)], "yaw": float(a)}
            for (x, y), a in zip(scene.centers_px, scene.yaws_px, strict=True)
        ]
        entries.append({"image": name, "blocks": blocks, "noise_sigma": scene.noise_sigma})
    return atomic_write_json(folder / "truth.json", {"scenes": entries})

"""Speed and accuracy of the block detector on 640x480 frames.

Measures, in one run and on the same machine: `cv2.fastNlMeansDenoising` alone (h=10,
template 7, search 21) on one grayscale frame, the paper pipeline (`method="paper"`) and the
fast variant (`method="fast"`) on the same frame (median of ``--repeats`` runs each), their
ratio, and the accuracy of both methods with both corner rules on the same scenes.

Scenes are synthetic by default (made here: anti-aliased rotated blocks of random colours on
a grey table, Gaussian noise). ``--scenes DIR`` reads rendered scenes instead: ``DIR`` holds
PNG images and ``truth.json``::

    {"scenes": [{"image": "scene_000.png",
                 "blocks": [{"center_px": [x, y], "yaw": radians}, ...]}, ...]}

where ``yaw`` is the long-axis angle in the image from +x towards +y (any value; compared
modulo pi). Usage::

    python benchmarks/vision_speed.py --json
    python benchmarks/vision_speed.py --render 30 --json
    python benchmarks/vision_speed.py --scenes runs/render/ --json
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from assemblyrl.vision.accuracy import TruthScene as Scene
from assemblyrl.vision.accuracy import accuracy
from assemblyrl.vision.detect import DetectParams, detect
from assemblyrl.vision.image import load_image

CONFIGS: dict[str, DetectParams] = {
    "paper/paper_corners": DetectParams(method="paper", corner_rule="paper"),
    "paper/min_area_rect": DetectParams(method="paper", corner_rule="min_area_rect"),
    "fast/paper_corners": DetectParams(method="fast", corner_rule="paper"),
    "fast/min_area_rect": DetectParams(method="fast", corner_rule="min_area_rect"),
}
PALETTE_BGR = ((40, 70, 100), (170, 215, 235), (40, 40, 200), (200, 60, 30), (20, 20, 20))


def _draw_block(image, centre, yaw, size, colour, k: int = 4) -> None:
    """Filled rotated rectangle, anti-aliased by drawing k times finer and averaging down."""
    u = np.array([math.cos(yaw), math.sin(yaw)]) * size[0] / 2
    v = np.array([-math.sin(yaw), math.cos(yaw)]) * size[1] / 2
    c = np.asarray(centre)
    corners = np.array([c - u - v, c + u - v, c + u + v, c - u + v])
    big = cv2.resize(image, None, fx=k, fy=k, interpolation=cv2.INTER_NEAREST)
    fine = np.round((corners * k + (k - 1) / 2) * 16).astype(np.int32)
    cv2.fillPoly(big, [fine], colour, lineType=cv2.LINE_8, shift=4)
    image[:] = cv2.resize(big, (image.shape[1], image.shape[0]), interpolation=cv2.INTER_AREA)


def synthetic_scenes(n: int, seed: int, noise: float, blocks: int = 6) -> list[Scene]:
    """``n`` 640x480 scenes of ``blocks`` non-touching 75x25 px blocks each."""
    rng = np.random.default_rng(seed)
    scenes = []
    for _ in range(n):
        image = np.full((480, 640, 3), 150, dtype=np.uint8)
        truth: list[tuple[float, float, float]] = []
        while len(truth) < blocks:
            c = rng.uniform([45, 45], [595, 435])
            if all(math.dist(c, t[:2]) > 90 for t in truth):
                yaw = float(rng.uniform(-math.pi, math.pi))
                colour = PALETTE_BGR[rng.integers(len(PALETTE_BGR))]
                _draw_block(image, c, yaw, (75.0, 25.0), colour)
                truth.append((float(c[0]), float(c[1]), yaw))
        noisy = image + rng.normal(0.0, noise, image.shape)
        scenes.append(Scene(np.clip(np.round(noisy), 0, 255).astype(np.uint8), tuple(truth)))
    return scenes


def rendered_scenes(n: int, seed: int) -> list[Scene]:
    """Scenes rendered by the simulator's wrist camera (3-8 blocks, noise, colours, light)."""
    from assemblyrl.experiments.scenes import render_scenes

    return [s.truth() for s in render_scenes(n, seed)]


def load_scenes(directory: Path) -> list[Scene]:
    """Rendered scenes: PNGs in ``directory`` listed with their truth in ``truth.json``."""
    spec = json.loads((directory / "truth.json").read_text(encoding="utf-8"))
    scenes = []
    for entry in spec["scenes"]:
        blocks = tuple(
            (float(b["center_px"][0]), float(b["center_px"][1]), float(b["yaw"]))
            for b in entry["blocks"]
        )
        scenes.append(Scene(load_image(directory / entry["image"]), blocks))
    return scenes


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``fn`` in milliseconds, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1000.0 * statistics.median(times)


def run(scenes: list[Scene], repeats: int) -> dict:
    """Timings on the first scene's frame, and accuracy of every configuration."""
    frame = scenes[0].image
    gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    nlm_ms = median_ms(lambda: cv2.fastNlMeansDenoising(gray, None, 10, 7, 21), repeats)
    paper_ms = median_ms(lambda: detect(frame, CONFIGS["paper/paper_corners"]), repeats)
    fast_ms = median_ms(lambda: detect(frame, CONFIGS["fast/min_area_rect"]), repeats * 5)
    return {
        "frame_px": [int(frame.shape[1]), int(frame.shape[0])],
        "opencv": cv2.__version__,
        "opencv_threads": cv2.getNumThreads(),
        "repeats": repeats,
        "nlm_alone_ms": round(nlm_ms, 3),
        "paper_pipeline_ms": round(paper_ms, 3),
        "fast_pipeline_ms": round(fast_ms, 3),
        "fast_vs_nlm_ratio": round(fast_ms / nlm_ms, 4),
        "scenes": len(scenes),
        "blocks": sum(len(s.blocks) for s in scenes),
        "accuracy": {name: accuracy(p, scenes).rounded() for name, p in CONFIGS.items()},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    parser.add_argument("--scenes", type=Path, help="folder of PNGs and truth.json")
    parser.add_argument(
        "--render", type=int, metavar="N", help="render N scenes in the simulator instead"
    )
    parser.add_argument("--n-scenes", type=int, default=20, help="synthetic scenes")
    parser.add_argument("--noise", type=float, default=8.0, help="synthetic noise sigma")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    if args.scenes:
        scenes = load_scenes(args.scenes)
        source = str(args.scenes)
    elif args.render:
        scenes = rendered_scenes(args.render, args.seed)
        source = f"rendered(seed={args.seed}, noise_sigma<=8, random colours and light)"
    else:
        scenes = synthetic_scenes(args.n_scenes, args.seed, args.noise)
        source = f"synthetic(seed={args.seed}, noise_sigma={args.noise})"
    if not scenes:
        print("no scenes to measure", file=sys.stderr)
        return 2
    report = {"source": source, **run(scenes, args.repeats)}
    if args.json:
        print(json.dumps(report))
    else:
        print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

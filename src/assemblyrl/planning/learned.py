"""A manipulation-cost model that generalises: segment time regressed on segment geometry.

`MeasuredCost` measures a new scene's segments by executing them, which grows with the square
of the block count. `LearnedCost` predicts each segment instead, from where the tool starts
and ends (`features`: distances, the base's swing, the wrist's turn, heights, the block's
size), with a linear model per segment kind fitted on segments measured in simulation across
many scenes; the travels (reach, carry) are then corrected by the residuals of the nearest
measured travels, which catches what no linear model does (a travel that brakes before it
can go on). `assemblyrl.experiments.cost_model` fits it; the model of each arm ships in
`planning/models/`. It is tied to what it was measured with: the measurement version, the
skill parameters and the motion settings are stored in it and checked.

Pure geometry and numpy: planning never imports the simulator.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assemblyrl.errors import PlanningError
from assemblyrl.executor import Carrier
from assemblyrl.planning.problem import HOME
from assemblyrl.types import BlockPose, Pose

#: the segments of a pick-and-place (as `planning.costs.SEGMENTS`)
KINDS = ("reach", "pick", "carry", "place")
#: the file layout of a fitted model; bump when its fields change
MODEL_VERSION = 1
#: where the fitted models ship: one per arm
MODELS = Path(__file__).parent / "models"
#: ridge regularisation of the fit (features are in metres and radians, targets timesteps)
RIDGE = 1e-6


def _pose(values: Sequence[float]) -> Pose:
    return Pose(*values[:4])


def _values(pose: Pose) -> tuple[float, float, float, float]:
    return (pose.x, pose.y, pose.z, pose.yaw)


def _move(a: Pose, b: Pose, base: Sequence[float]) -> list[float]:
    """A free travel from tool pose `a` to `b`: how far, how much the base swings and the
    wrist turns, how high and how far out it starts and ends, and their products (the time
    of a time-optimal joint motion is no linear function of any one of them)."""
    dxy = math.hypot(b.x - a.x, b.y - a.y)
    dz = b.z - a.z
    d = math.hypot(dxy, dz)
    turn = abs(math.remainder(b.yaw - a.yaw, math.tau))
    heading_a = math.atan2(a.y - base[1], a.x - base[0])
    heading_b = math.atan2(b.y - base[1], b.x - base[0])
    swing = abs(math.remainder(heading_b - heading_a, math.tau))
    out_a = math.hypot(a.x - base[0], a.y - base[1])
    out_b = math.hypot(b.x - base[0], b.y - base[1])
    reach = abs(out_b - out_a)
    terms = [d, math.sqrt(d), abs(dz), turn, math.sqrt(turn), swing, math.sqrt(swing), reach,
             out_a, out_b, a.z, b.z]  # fmt: skip
    products = [x * y for i, x in enumerate(terms) for y in terms[i:]]
    return [1.0, *terms, *products]


def _line(top: Pose, bottom: Pose, back: Pose, width: float, base: Sequence[float]) -> list[float]:
    """A straight descent from `top` to `bottom`, a grip, and a rise to `back`."""
    out = math.hypot(bottom.x - base[0], bottom.y - base[1])
    down, up = top.z - bottom.z, back.z - bottom.z
    return [1.0, down, math.sqrt(max(down, 0.0)), up, math.sqrt(max(up, 0.0)), out, bottom.z, width]


def segment_geometry(
    carrier: Carrier, block: BlockPose, slot: str, start: Pose, at_rest: bool
) -> dict[str, tuple[float, ...]]:
    """What each segment of carrying `block` into `slot` moves through, as plain numbers:
    the arm leaving `start` (at rest there, or moving on from a retreat)."""
    w = carrier.waypoints(block, slot)
    width = min(block.spec.size[:2])
    approach, grasp, lift, above_slot, release, retreat = (
        _values(w[i].pose) for i in (1, 2, 4, 5, 6, 8)
    )
    return {
        "reach": (*_values(start), float(at_rest), *approach),
        "pick": (*approach, *grasp, *lift, width),
        "carry": (*lift, *above_slot),
        "place": (*above_slot, *release, *retreat, width),
    }


def features(kind: str, raw: Sequence[float], base: Sequence[float]) -> list[float]:
    """A segment's features from its geometry (`segment_geometry`)."""
    if kind == "reach":
        return [*_move(_pose(raw[:4]), _pose(raw[5:9]), base), raw[4]]
    if kind == "carry":
        return _move(_pose(raw[:4]), _pose(raw[4:8]), base)
    top, bottom, back = _pose(raw[:4]), _pose(raw[4:8]), _pose(raw[8:12])
    return _line(top, bottom, back, raw[12], base)


#: the segments whose time the linear model misses in places (a travel that has to brake
#: before it can go on): their residuals are corrected from the nearest measured ones
CORRECTED = ("reach", "carry")
#: how many measured neighbours correct a prediction, and the distance (in embedding units)
#: that keeps a neighbour right on top from taking all the weight
NEIGHBOURS = 5
SOFTENING = 0.02


def embedding(kind: str, raw: Sequence[float]) -> np.ndarray:
    """Where a travel starts and ends (positions, yaw as cos and sin, at rest or moving):
    the space the nearest measured travels are looked up in."""
    r = list(raw)
    if kind == "reach":
        start, rest, end = r[0:4], r[4], r[5:9]
        extra = [0.3 * rest]
    else:
        start, end, extra = r[0:4], r[4:8], []

    def turned(p):
        return [*p[:3], math.cos(p[3]), math.sin(p[3])]

    return np.array([*turned(start), *extra, *turned(end)])


@dataclass(frozen=True, eq=False)
class CostModel:
    """Linear segment models of one arm, the measured travels that correct them, and what
    they were measured with.

    Attributes:
        robot: the arm, and `base`, where it stands (features are relative to it).
        key: the measurement version, skill parameters and motion settings (as JSON text).
        coefficients: per segment kind, the weights of its features.
        neighbours: per corrected kind, the measured travels' embeddings and residuals.
        fit: how well it fitted (errors on held-out segments and episodes), for reports.
    """

    robot: str
    key: str
    base: tuple[float, ...]
    coefficients: Mapping[str, tuple[float, ...]]
    neighbours: Mapping[str, tuple[np.ndarray, np.ndarray]]
    fit: Mapping[str, float]

    def predict(self, kind: str, raw: Sequence[float]) -> float:
        """A segment's predicted timesteps from its geometry (at least one physics step)."""
        value = float(np.dot(self.coefficients[kind], features(kind, raw, self.base)))
        if kind in self.neighbours:
            points, residuals = self.neighbours[kind]
            distance = np.linalg.norm(points - embedding(kind, raw), axis=1)
            near = np.argsort(distance)[:NEIGHBOURS]
            weights = 1.0 / (distance[near] + SOFTENING)
            value += float(weights @ residuals[near] / weights.sum())
        return max(value, 0.05)

    def save(self, path: Path) -> Path:
        data = {
            "version": MODEL_VERSION,
            "robot": self.robot,
            "key": self.key,
            "base": list(self.base),
            "coefficients": {k: list(v) for k, v in self.coefficients.items()},
            "neighbours": {
                k: {"points": np.round(p, 5).tolist(), "residuals": np.round(r, 3).tolist()}
                for k, (p, r) in self.neighbours.items()
            },
            "fit": dict(self.fit),
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, separators=(",", ":")) + "\n")
        return path

    @classmethod
    def load(cls, path: Path) -> CostModel:
        """A saved model; PlanningError naming the file if it is missing or not one."""
        try:
            data = json.loads(path.read_text())
            if data.get("version") != MODEL_VERSION:
                raise ValueError(f"version {data.get('version')!r}, expected {MODEL_VERSION}")
            coefficients = {k: tuple(float(v) for v in data["coefficients"][k]) for k in KINDS}
            neighbours = {
                k: (np.asarray(v["points"], float), np.asarray(v["residuals"], float))
                for k, v in data["neighbours"].items()
            }
            base = tuple(float(v) for v in data["base"])
            fit = dict(data.get("fit", {}))
            if sorted(neighbours) != sorted(CORRECTED):
                raise ValueError(f"it corrects {sorted(neighbours)}, not {list(CORRECTED)}")
            for kind in KINDS:  # fitted on the features this code computes?
                wanted = len(features(kind, _PROBE[kind], base))
                if len(coefficients[kind]) != wanted:
                    raise ValueError(f"{kind} has {len(coefficients[kind])} weights, not {wanted}")
            return cls(data["robot"], data["key"], base, coefficients, neighbours, fit)
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise PlanningError(f"{path}: not a learned cost model ({exc})") from None


#: a geometry of each kind, to count the features the code computes
_PROBE = {"reach": (0.0,) * 9, "pick": (0.0,) * 13, "carry": (0.0,) * 8, "place": (0.0,) * 13}


def fit_linear(samples: Sequence[tuple[Sequence[float], float]]) -> tuple[float, ...]:
    """Least squares (a little ridge, so a feature that never varies gets no weight)."""
    x = np.array([f for f, _ in samples], dtype=float)
    y = np.array([t for _, t in samples], dtype=float)
    gram = x.T @ x + RIDGE * len(y) * np.eye(x.shape[1])
    return tuple(float(v) for v in np.linalg.solve(gram, x.T @ y))


def fit_model(
    robot: str,
    key: str,
    base: Sequence[float],
    samples: Mapping[str, Sequence[tuple[Sequence[float], float]]],
) -> CostModel:
    """The linear model of each kind on its features, and for the travels the residuals it
    leaves on the samples (`samples`: per kind, (geometry, measured timesteps))."""
    base = tuple(base)
    coefficients = {
        kind: fit_linear([(features(kind, raw, base), t) for raw, t in samples[kind]])
        for kind in KINDS
    }
    neighbours = {}
    for kind in CORRECTED:
        points = np.array([embedding(kind, raw) for raw, _ in samples[kind]])
        linear = [
            float(np.dot(coefficients[kind], features(kind, raw, base))) for raw, _ in samples[kind]
        ]
        residuals = np.array([t for _, t in samples[kind]]) - np.array(linear)
        neighbours[kind] = (points, residuals)
    return CostModel(robot, key, base, coefficients, neighbours, {})


class LearnedCost:
    """cost(location, block, slot) predicted segment by segment (see the module docstring).

    Args:
        model: the fitted segment models.
        carrier: the waypoints of every carry (the scene's slots, skills and arm base).
        blocks: the loose blocks, where they are believed to be.
        start: the tool pose the arm leaves from first (at rest there).
    """

    def __init__(
        self, model: CostModel, carrier: Carrier, blocks: Sequence[BlockPose], start: Pose
    ) -> None:
        self.model, self.carrier, self.start = model, carrier, start
        self.blocks = {b.id: b for b in blocks}
        self._memo: dict[tuple[str, str, str], float] = {}

    def _leaving(self, location: str) -> tuple[Pose, bool]:
        if location == HOME:
            return self.start, True
        return self.carrier.retreat(location), False

    def __call__(self, location: str, block: str, slot: str) -> float:
        key = (location, block, slot)
        if key not in self._memo:
            start, at_rest = self._leaving(location)
            raw = segment_geometry(self.carrier, self.blocks[block], slot, start, at_rest)
            self._memo[key] = sum(self.model.predict(k, raw[k]) for k in KINDS)
        return self._memo[key]

    def close(self) -> None:
        """Nothing to let go (the measured model's interface)."""


def model_path(robot: str) -> Path:
    """Where the fitted model of `robot` ships."""
    return MODELS / f"cost_{robot}.json"


def shipped_model(robot: str, key: str) -> CostModel:
    """The fitted model of `robot`, checked against what costs are measured with now.

    Raises:
        PlanningError: no model for the arm, or one measured with other settings.
    """
    path = model_path(robot)
    if not path.exists():
        raise PlanningError(f"no learned cost model for {robot!r}; use --cost measured")
    model = CostModel.load(path)
    if model.key != key:
        raise PlanningError(
            f"the learned cost model of {robot!r} was fitted for other motion or skill settings "
            "(or an older cost lab); use --cost measured, or fit it again: "
            "python -m assemblyrl.experiments.cost_model"
        )
    return model

"""Grasp-point regression: block centre in pixels -> arm displacement in metres.

The paper (section 3.2) fits a linear model from the block centre (x_px, y_px) to the arm's
displacement (dx, dy) from the observation pose to the point above the block, on 50 human
demonstrations, and reports R² of 0.9865 (x) and 0.9985 (y). `LinearPixelModel` is that
model: each output is linear in both pixel coordinates plus an intercept, fitted by ordinary
least squares. It is exact for a camera looking straight down.

`HomographyModel` is the camera-model alternative: a pinhole camera maps the table plane to
the image by a homography, and the displacement is an affine function of the table point,
so pixels map to displacements by a homography; it also holds for a tilted camera.

Both models have the same interface: ``fit``, ``predict``, ``to_json``/``from_json``
(plain JSON-ready dicts with a ``"kind"`` field). Saved models are JSON files written
atomically.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from numbers import Real
from pathlib import Path
from typing import ClassVar, Protocol

import cv2
import numpy as np

from assemblyrl.errors import CalibrationError
from assemblyrl.inputs import quote, read_input_file, show_path
from assemblyrl.outputs import atomic_write_text as write_text_atomic
from assemblyrl.vision.corners import wrap_half_turn
from assemblyrl.vision.demonstrations import (  # noqa: F401  (part of the calibration API)
    Demonstrations,
    load_demonstrations_csv,
    save_demonstrations_csv,
)

_FORMAT_VERSION = 1
#: A model file is a few hundred bytes; anything this large is not one.
MAX_MODEL_BYTES = 1 << 20


class PixelModel(Protocol):
    """A fitted map from pixel centres ``(N, 2)`` to displacements ``(N, 2)`` in metres."""

    kind: ClassVar[str]
    min_samples: ClassVar[int]

    def predict(self, pixels: np.ndarray) -> np.ndarray: ...

    def to_json(self) -> dict[str, object]: ...


def as_points(name: str, values: object, min_rows: int = 1) -> np.ndarray:
    """Validate an ``(N, 2)`` array of finite numbers; raise CalibrationError otherwise."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise CalibrationError(f"{name} must be an (N, 2) array of numbers") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise CalibrationError(f"{name} has shape {arr.shape}; expected (N, 2)")
    if arr.shape[0] < min_rows:
        raise CalibrationError(f"{name} has {arr.shape[0]} rows; at least {min_rows} needed")
    if not np.all(np.isfinite(arr)):
        raise CalibrationError(f"{name} contains NaN or infinite values")
    return arr


def _pairs(pixels: object, displacements: object, min_rows: int, kind: str):
    px = as_points("pixels", pixels)
    disp = as_points("displacements", displacements)
    if px.shape[0] != disp.shape[0]:
        raise CalibrationError(
            f"{px.shape[0]} pixel rows but {disp.shape[0]} displacement rows; they must pair up"
        )
    if px.shape[0] < min_rows:
        raise CalibrationError(
            f"the {kind} model needs at least {min_rows} samples, got {px.shape[0]}; "
            "record more demonstrations"
        )
    return px, disp


def _predict_input(pixels: object) -> tuple[np.ndarray, bool]:
    """Pixels as ``(N, 2)``, and whether the caller passed a single ``(2,)`` point."""
    arr = np.asarray(pixels, dtype=np.float64)
    single = arr.shape == (2,)
    return as_points("pixels", arr.reshape(1, 2) if single else arr), single


def _matrix(data: dict, key: str, shape: tuple[int, int]) -> np.ndarray:
    """A field holding a list of `shape[0]` rows of `shape[1]` finite numbers, as an array."""
    if key not in data:
        raise CalibrationError(f"model JSON lacks the field {key!r}")
    rows, expected = data[key], f"a {shape[0]}x{shape[1]} matrix (a list of {shape[0]} rows)"
    ok = isinstance(rows, list) and len(rows) == shape[0]
    if not ok or not all(isinstance(row, list) and len(row) == shape[1] for row in rows):
        raise CalibrationError(f"model JSON field {key!r} must be {expected}, got {quote(rows)}")
    # json gives bools and strings too, which numpy would quietly turn into numbers
    if not all(isinstance(v, Real) and not isinstance(v, bool) for row in rows for v in row):
        raise CalibrationError(f"model JSON field {key!r} must hold numbers, got {quote(rows)}")
    arr = np.array(rows, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise CalibrationError(f"model JSON field {key!r} holds NaN or infinite numbers")
    return arr


def _require_invertible(jacobian: np.ndarray, key: str) -> None:
    """Refuse a map that sends the image to a line: no block position could be recovered."""
    with np.errstate(all="ignore"):
        det = float(np.linalg.det(jacobian))
    scale = float(np.abs(jacobian).max())
    if not math.isfinite(det) or scale == 0 or abs(det) <= 1e-12 * scale ** len(jacobian):
        raise CalibrationError(
            f"model JSON field {key!r} is degenerate (it maps the image onto a line)"
        )


@dataclass(frozen=True)
class LinearPixelModel:
    """dx = a_x x + b_x y + c_x, dy = a_y x + b_y y + c_y (x, y in pixels, d in metres).

    Attributes:
        coefficients: ((a_x, b_x, c_x), (a_y, b_y, c_y)).
    """

    coefficients: tuple[tuple[float, float, float], tuple[float, float, float]]
    kind: ClassVar[str] = "linear"
    min_samples: ClassVar[int] = 3

    @classmethod
    def fit(cls, pixels: np.ndarray, displacements: np.ndarray) -> LinearPixelModel:
        """Ordinary least squares on ``(N, 2)`` pixels and ``(N, 2)`` displacements.

        Raises:
            CalibrationError: bad shapes, fewer than 3 samples, or collinear pixels.
        """
        px, disp = _pairs(pixels, displacements, cls.min_samples, cls.kind)
        design = np.column_stack([px, np.ones(len(px))])
        if np.linalg.matrix_rank(design) < 3:
            raise CalibrationError(
                "the demonstration pixels lie on one line; spread the blocks over the image"
            )
        coef, *_ = np.linalg.lstsq(design, disp, rcond=None)  # (3, 2)
        rows = tuple(tuple(float(v) for v in col) for col in coef.T)
        return cls(coefficients=rows)  # type: ignore[arg-type]

    def predict(self, pixels: np.ndarray) -> np.ndarray:
        """Displacements in metres for ``(N, 2)`` (or a single ``(2,)``) pixel centres."""
        px, single = _predict_input(pixels)
        coef = np.asarray(self.coefficients)
        out = px @ coef[:, :2].T + coef[:, 2]
        return out[0] if single else out

    def jacobian(self) -> np.ndarray:
        """d(displacement)/d(pixel), ``(2, 2)``, metres per pixel (constant)."""
        return np.asarray(self.coefficients)[:, :2].copy()

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict with ``"kind": "linear"``."""
        return {"kind": self.kind, "coefficients": [list(r) for r in self.coefficients]}

    @classmethod
    def from_json(cls, data: dict) -> LinearPixelModel:
        """Inverse of `to_json`; raises CalibrationError for a malformed dict."""
        coef = _matrix(data, "coefficients", (2, 3))
        _require_invertible(coef[:, :2], "coefficients")
        return cls(coefficients=tuple(tuple(float(v) for v in r) for r in coef))  # type: ignore[arg-type]


@dataclass(frozen=True)
class HomographyModel:
    """[dx, dy, 1] ~ H [x, y, 1]: a projective map from the image to the displacement plane.

    Attributes:
        matrix: the 3x3 homography, rows, normalised so that H[2][2] = 1.
    """

    matrix: tuple[tuple[float, float, float], ...]
    kind: ClassVar[str] = "homography"
    min_samples: ClassVar[int] = 4

    @classmethod
    def fit(cls, pixels: np.ndarray, displacements: np.ndarray) -> HomographyModel:
        """Least-squares homography (`cv2.findHomography`, all points, no RANSAC).

        Raises:
            CalibrationError: bad shapes, fewer than 4 samples, or a degenerate layout.
        """
        px, disp = _pairs(pixels, displacements, cls.min_samples, cls.kind)
        h, _ = cv2.findHomography(px.reshape(-1, 1, 2), disp.reshape(-1, 1, 2), 0)
        if h is None or not np.all(np.isfinite(h)) or abs(h[2, 2]) < 1e-12:
            raise CalibrationError(
                "no homography fits these samples (three of them on one line?); spread the "
                "blocks over the image"
            )
        h = h / h[2, 2]
        return cls(matrix=tuple(tuple(float(v) for v in r) for r in h))

    def predict(self, pixels: np.ndarray) -> np.ndarray:
        """Displacements in metres for ``(N, 2)`` (or a single ``(2,)``) pixel centres."""
        px, single = _predict_input(pixels)
        h = np.asarray(self.matrix)
        mapped = np.column_stack([px, np.ones(len(px))]) @ h.T
        out = mapped[:, :2] / mapped[:, 2:3]
        return out[0] if single else out

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict with ``"kind": "homography"``."""
        return {"kind": self.kind, "matrix": [list(r) for r in self.matrix]}

    @classmethod
    def from_json(cls, data: dict) -> HomographyModel:
        """Inverse of `to_json`; raises CalibrationError for a malformed dict."""
        h = _matrix(data, "matrix", (3, 3))
        _require_invertible(h, "matrix")
        if h[2, 2] == 0:
            raise CalibrationError("model JSON field 'matrix' must have a non-zero last entry")
        h = h / h[2, 2]  # saved models are normalised already; hand-made ones may not be
        return cls(matrix=tuple(tuple(float(v) for v in r) for r in h))


#: Model classes by their ``kind``.
MODEL_KINDS: dict[str, type] = {m.kind: m for m in (LinearPixelModel, HomographyModel)}


def r2_per_axis(
    model: PixelModel, pixels: np.ndarray, displacements: np.ndarray
) -> tuple[float, float]:
    """Coefficient of determination of ``model`` on each displacement axis.

    Returns:
        (r2_x, r2_y); NaN on an axis whose displacements are all equal (R² undefined).
    """
    px, disp = _pairs(pixels, displacements, 1, model.kind)
    residual = disp - model.predict(px)
    ss_res = (residual**2).sum(axis=0)
    ss_tot = ((disp - disp.mean(axis=0)) ** 2).sum(axis=0)
    spread = np.ptp(disp, axis=0)
    r2 = [
        1.0 - r / t if d > 0 else math.nan for r, t, d in zip(ss_res, ss_tot, spread, strict=True)
    ]
    return float(r2[0]), float(r2[1])


def world_yaw(model: PixelModel, center_px: tuple[float, float], yaw_px: float) -> float:
    """Map a block's image yaw to its yaw in the displacement (robot) frame.

    The model's local Jacobian at the centre carries the long-axis direction: the centre and
    points half a pixel either side of it along the axis are mapped, and the angle of the
    mapped vector is taken. A mirror between image and robot axes (image y down, robot y
    left, say) is handled by the map itself.

    Args:
        model: a fitted pixel model.
        center_px: the block centre in pixels.
        yaw_px: the long-axis angle in the image, radians (`Detection.yaw`).

    Returns:
        Long-axis angle in the robot frame from +x towards +y, in (-pi/2, pi/2].
    """
    c = np.asarray(center_px, dtype=np.float64)
    step = 0.5 * np.array([math.cos(yaw_px), math.sin(yaw_px)])
    a, b = model.predict(np.stack([c - step, c + step]))
    v = b - a
    if not np.all(np.isfinite(v)) or np.hypot(*v) == 0:
        raise CalibrationError(f"the model is degenerate at pixel {tuple(center_px)}")
    return wrap_half_turn(math.atan2(v[1], v[0]))


def model_from_json(data: object, source: str = "model JSON") -> PixelModel:
    """Build a model from a dict made by ``to_json``, dispatching on ``"kind"``.

    Raises:
        CalibrationError: one line starting with `source`, for anything but a valid model.
    """
    if not isinstance(data, dict) or "kind" not in data:
        raise CalibrationError(
            f"{source}: expected a JSON object with a 'kind' field, got {quote(data)}"
        )
    version = data.get("format_version", _FORMAT_VERSION)
    if version != _FORMAT_VERSION or isinstance(version, bool):
        raise CalibrationError(
            f"{source}: model format_version {quote(version)} is not {_FORMAT_VERSION}, the "
            "only one this assemblyrl reads; fit the model again"
        )
    kind = data["kind"]
    cls = MODEL_KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise CalibrationError(
            f"{source}: unknown model kind {quote(kind)}; known: {', '.join(sorted(MODEL_KINDS))}"
        )
    try:
        return cls.from_json(data)
    except CalibrationError as exc:
        raise CalibrationError(f"{source}: {exc}") from None


def save_model(model: PixelModel, path: str | Path) -> Path:
    """Write a model as JSON (atomically); returns the path.

    Raises:
        CalibrationError: the file cannot be written.
    """
    data = {"format_version": _FORMAT_VERSION, **model.to_json()}
    try:
        return write_text_atomic(path, json.dumps(data, indent=2) + "\n")
    except OSError as exc:
        reason = exc.strerror or exc
        raise CalibrationError(
            f"cannot write calibration model {show_path(path)}: {reason}"
        ) from None


def load_model(path: str | Path) -> PixelModel:
    """Read a model written by `save_model`.

    Raises:
        CalibrationError: one line naming the file: it is missing, a folder or a pipe,
            unreadable, empty, not JSON, or not a valid model.
    """
    name = show_path(path)
    data = read_input_file(path, "calibration model", CalibrationError, MAX_MODEL_BYTES)
    if not data.strip():
        raise CalibrationError(f"{name}: the calibration model file is empty")
    try:
        parsed = json.loads(data.decode("utf-8-sig"))
    except json.JSONDecodeError as exc:
        raise CalibrationError(f"{name}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except (UnicodeDecodeError, RecursionError, ValueError):  # binary, too deep, huge numbers
        raise CalibrationError(f"{name}: not a calibration model (not JSON text)") from None
    return model_from_json(parsed, source=name)


@dataclass(frozen=True)
class ModelScore:
    """How well one model kind fits the demonstrations.

    Attributes:
        kind: model kind.
        r2_x: R² on x of the model fitted on all samples (the paper's figure of merit).
        r2_y: R² on y, likewise.
        holdout_mean_error_mm: mean Euclidean error on the held-out samples of the model
            fitted on the rest, millimetres (NaN without a holdout).
        holdout_max_error_mm: largest such error, millimetres.
    """

    kind: str
    r2_x: float
    r2_y: float
    holdout_mean_error_mm: float
    holdout_max_error_mm: float


@dataclass(frozen=True)
class CalibrationReport:
    """Scores of each model kind on one demonstration set."""

    samples: int
    holdout_samples: int
    scores: tuple[ModelScore, ...]

    def score(self, kind: str) -> ModelScore:
        """The score of one model kind; KeyError if it was not fitted."""
        for s in self.scores:
            if s.kind == kind:
                return s
        raise KeyError(kind)

    def summary(self) -> str:
        """A printable table, one line per model kind."""
        lines = [f"{self.samples} samples, {self.holdout_samples} held out"]
        lines += [
            f"{s.kind:<10} R2 x {s.r2_x:.4f}  y {s.r2_y:.4f}  holdout error mean "
            f"{s.holdout_mean_error_mm:.2f} mm  max {s.holdout_max_error_mm:.2f} mm"
            for s in self.scores
        ]
        return "\n".join(lines)


def _score(cls: type, px: np.ndarray, disp: np.ndarray, hold: np.ndarray) -> tuple:
    train = np.setdiff1d(np.arange(len(px)), hold)
    if len(train) < cls.min_samples:
        raise CalibrationError(
            f"the {cls.kind} model needs at least {cls.min_samples} training samples, "
            f"{len(train)} are left after holding out {len(hold)}; record more "
            "demonstrations or lower holdout_fraction"
        )
    errors_mm = np.array([math.nan])
    if len(hold):
        held = cls.fit(px[train], disp[train])
        errors_mm = np.hypot(*(held.predict(px[hold]) - disp[hold]).T) * 1000.0
    model = cls.fit(px, disp)
    r2_x, r2_y = r2_per_axis(model, px, disp)
    score = ModelScore(cls.kind, r2_x, r2_y, float(errors_mm.mean()), float(errors_mm.max()))
    return model, score


def fit_and_evaluate(
    pixels: np.ndarray,
    displacements: np.ndarray,
    holdout_fraction: float = 0.2,
    rng: np.random.Generator | int = 0,
    kinds: tuple[str, ...] = ("linear", "homography"),
) -> tuple[dict[str, PixelModel], CalibrationReport]:
    """Fit each model kind and score it on a random holdout.

    The holdout errors come from models fitted on the remaining samples; the returned
    models, and their R², are then fitted on all samples (what a user deploys).

    Args:
        pixels: ``(N, 2)`` block centres in pixels.
        displacements: ``(N, 2)`` arm displacements in metres.
        holdout_fraction: share of samples held out, in [0, 1); at least one if > 0.
        rng: generator or seed for the split (same seed, same split).
        kinds: model kinds to fit, from `MODEL_KINDS`.

    Returns:
        (models by kind, report).

    Raises:
        CalibrationError: bad inputs, an unknown kind, or too few samples for a kind.
    """
    px, disp = _pairs(pixels, displacements, LinearPixelModel.min_samples, "linear")
    if not 0 <= holdout_fraction < 1:
        raise CalibrationError(f"holdout_fraction={holdout_fraction}; use a value in [0, 1)")
    unknown = [k for k in kinds if k not in MODEL_KINDS]
    if unknown or not kinds:
        raise CalibrationError(f"unknown model kinds {unknown}; known: {sorted(MODEL_KINDS)}")
    n_hold = max(1, round(holdout_fraction * len(px))) if holdout_fraction > 0 else 0
    hold = np.sort(np.random.default_rng(rng).permutation(len(px))[:n_hold])
    models: dict[str, PixelModel] = {}
    scores = []
    for kind in kinds:
        models[kind], score = _score(MODEL_KINDS[kind], px, disp, hold)
        scores.append(score)
    return models, CalibrationReport(len(px), n_hold, tuple(scores))

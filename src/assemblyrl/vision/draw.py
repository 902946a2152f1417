"""Overlays of detections on images, and plots of a calibration fit.

`draw_detections` outlines accepted blocks in red as the paper's figure 6 does, with a dot
and a short long-axis tick at each centre and the block's id: D1..DN in the order of
`DetectionResult.detections`, the ids `run --state vision` and `detect` reports give them;
rejected contours are outlined in orange with their reason.

`plot_calibration` draws the paper's figures 2 and 3: the demonstrations and the model's
line, displacement against pixel coordinate, one PNG per axis. Matplotlib is imported only
there, with the non-interactive Agg canvas, so importing this module stays cheap.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import cv2
import numpy as np

from assemblyrl.errors import CalibrationError
from assemblyrl.outputs import atomic_write_bytes as write_bytes_atomic
from assemblyrl.vision.calibrate import PixelModel, as_points, r2_per_axis
from assemblyrl.vision.detect import DetectionResult, detection_id
from assemblyrl.vision.image import to_bgr

#: BGR colours.
DETECTION_BGR = (0, 0, 255)
REJECTION_BGR = (0, 165, 255)
_SHADOW_BGR = (0, 0, 0)
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _text(image: np.ndarray, text: str, origin, colour, scale: float = 0.45) -> None:
    """Text on a dark box, kept inside the image, with its bottom-left corner at ``origin``."""
    (w, h), base = cv2.getTextSize(text, _FONT, scale, 1)
    x = min(max(round(float(origin[0])), 1), max(image.shape[1] - w - 2, 1))
    y = min(max(round(float(origin[1])), h + 2), image.shape[0] - base - 1)
    cv2.rectangle(image, (x - 1, y - h - 2), (x + w + 1, y + base), _SHADOW_BGR, -1)
    cv2.putText(image, text, (x, y), _FONT, scale, colour, 1, cv2.LINE_AA)


def _fixed(points) -> np.ndarray:
    """Points as int32 with 4 fractional bits, for sub-pixel OpenCV drawing."""
    return np.round(np.asarray(points, dtype=np.float64) * 16).astype(np.int32).reshape(-1, 1, 2)


def _point(p) -> tuple[int, int]:
    """One point with 4 fractional bits, as the tuple `cv2.line` and `cv2.circle` take."""
    return (round(float(p[0]) * 16), round(float(p[1]) * 16))


def draw_detections(
    image: np.ndarray, result: DetectionResult, *, channels: str = "bgr"
) -> np.ndarray:
    """Draw a detection result on a copy of an image.

    Args:
        image: the image the result came from (grayscale or colour, ``uint8``).
        result: what `detect` returned for it.
        channels: channel order of a colour ``image``, ``"bgr"`` or ``"rgb"``.

    Returns:
        A new BGR ``uint8`` image ``(H, W, 3)``; the input is not modified.
    """
    out = to_bgr(image, channels)
    for index, det in enumerate(result.detections):
        cv2.polylines(out, [_fixed(det.corners_px)], True, DETECTION_BGR, 2, cv2.LINE_AA, 4)
        centre = np.asarray(det.center_px)
        tip = centre + 0.35 * det.size_px[0] * np.array([math.cos(det.yaw), math.sin(det.yaw)])
        cv2.line(out, _point(centre), _point(tip), DETECTION_BGR, 1, cv2.LINE_AA, 4)
        cv2.circle(out, _point(centre), 3 * 16, DETECTION_BGR, -1, cv2.LINE_AA, 4)
        corners = np.asarray(det.corners_px)
        label = detection_id(index)
        _text(out, label, (corners[:, 0].min(), corners[:, 1].min() - 4), DETECTION_BGR)
    for rejection, outline in zip(result.rejected, result.rejected_outlines, strict=False):
        if len(outline) >= 2:
            cv2.polylines(out, [_fixed(outline)], True, REJECTION_BGR, 1, cv2.LINE_AA, 4)
        _text(out, rejection.reason, rejection.center_px, REJECTION_BGR, 0.4)
    if result.specks:
        _text(out, f"{result.specks} specks ignored", (5, out.shape[0] - 8), REJECTION_BGR, 0.4)
    return out


def _axis_figure(pixel_coord, displacement, line_px, line_disp, axis: str, r2: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.scatter(pixel_coord, displacement * 1000, s=14, label="demonstrations")
    ax.plot(line_px, line_disp * 1000, color="tab:red", label=f"model fit (R² = {r2:.6f})")
    ax.set_xlabel(f"block centre {axis} (pixels)")
    ax.set_ylabel(f"arm displacement d{axis} (mm)")
    ax.set_title(f"{axis}: displacement against pixel position")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return buffer.getvalue()


def plot_calibration(
    pixels: np.ndarray, displacements: np.ndarray, model: PixelModel, out_dir: str | Path
) -> tuple[Path, Path]:
    """Write the paper's figures 2 and 3 for a fitted model: one PNG per axis.

    Each plot shows the demonstrations (displacement on that axis against the pixel
    coordinate on the same axis) and the model's prediction along that coordinate, with
    the other pixel coordinate held at its mean.

    Args:
        pixels: ``(N, 2)`` block centres in pixels.
        displacements: ``(N, 2)`` arm displacements in metres.
        model: a fitted pixel model.
        out_dir: folder for ``calibration_x.png`` and ``calibration_y.png`` (created).

    Returns:
        The two paths written.

    Raises:
        CalibrationError: bad inputs, or the files cannot be written.
    """
    px = as_points("pixels", pixels, min_rows=1)
    disp = as_points("displacements", displacements, min_rows=1)
    r2 = r2_per_axis(model, px, disp)
    paths = []
    for axis, i in (("x", 0), ("y", 1)):
        line = np.tile(px.mean(axis=0), (100, 1))
        line[:, i] = np.linspace(px[:, i].min(), px[:, i].max(), 100)
        png = _axis_figure(px[:, i], disp[:, i], line[:, i], model.predict(line)[:, i], axis, r2[i])
        path = Path(out_dir) / f"calibration_{axis}.png"
        try:
            paths.append(write_bytes_atomic(path, png))
        except OSError as exc:
            raise CalibrationError(f"cannot write plot {path}: {exc.strerror}") from None
    return paths[0], paths[1]

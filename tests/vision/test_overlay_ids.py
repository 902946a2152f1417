"""Overlays label blocks with the ids results give them: D1..DN."""

from __future__ import annotations

import numpy as np
from synth import TABLE_BGR, draw_block

import assemblyrl.vision.draw as draw
from assemblyrl.vision.detect import DetectParams, detect


def test_overlay_labels_are_the_detection_ids(monkeypatch):
    image = np.empty((240, 640, 3), dtype=np.uint8)
    image[:] = TABLE_BGR
    for x in (100, 300, 500):
        draw_block(image, (x, 120), 0.3, (75, 25), (40, 70, 100))
    result = detect(image, DetectParams(method="fast"))
    assert len(result.detections) == 3
    texts = []
    real = draw._text

    def record(out, text, *args):
        texts.append(text)
        real(out, text, *args)

    monkeypatch.setattr(draw, "_text", record)
    draw.draw_detections(image, result)
    assert texts == ["D1", "D2", "D3"]

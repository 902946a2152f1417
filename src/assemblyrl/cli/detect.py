"""`assemblyrl detect`: find blocks in a top-down image (`DetectRequest`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from assemblyrl.cli.common import add_shared, report


def add(sub) -> None:
    det = sub.add_parser("detect", help="find blocks in a top-down image")
    det.add_argument("image", type=Path, help="a top-down image (PNG, JPEG, BMP, TIFF)")
    det.add_argument("--fast", action="store_true", help="the fast variant (video rate)")
    det.add_argument("--overlay", type=Path, help="write the image with outlines as PNG")
    add_shared(det)
    det.set_defaults(handler=command)


def command(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.vision import DetectRequest, run_detect

    request = DetectRequest(args.image, "fast" if args.fast else "paper", args.overlay)
    return report(args, lambda: run_detect(request), text)


def text(result: dict) -> str:
    found = result["detections"]
    lines = [f"{len(found)} blocks, {len(result['rejected'])} contours rejected"]
    for d in found:
        lines.append(
            f"  {d['id']}: centre {d['center_px']} px, yaw {d['yaw_deg']} deg, {d['area_px']} px²"
        )
    lines += [f"  rejected at {r['center_px']}: {r['reason']}" for r in result["rejected"]]
    lines += [f"wrote {path}" for path in result["written"]]
    return "\n".join(lines)

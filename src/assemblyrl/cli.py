"""`assemblyrl`: the command line.

Every subcommand is a function registered in `COMMANDS`; a user mistake (`AssemblyError`, a bad
option) prints one line on stderr and exits with code 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from assemblyrl.errors import AssemblyError, ConfigError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit code 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise ConfigError(f"{self.prog}: {message}")


@contextlib.contextmanager
def json_stdout(enabled: bool) -> Iterator:
    """Keep stdout for the one JSON object: anything else (PyBullet's C prints) goes to stderr."""
    if not enabled:
        yield sys.stdout
        return
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    out = os.fdopen(os.dup(saved), "w")
    try:
        yield out
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        out.flush()
        out.close()


def _add_run(sub) -> None:
    run = sub.add_parser("run", help="assemble a structure in simulation")
    run.add_argument("--structure", default="tower", help="tower, wall, tower:N, wall:LxC, FILE")
    run.add_argument("--robot", default="panda")
    run.add_argument(
        "--state", default="vision", help="where block poses come from: vision (camera) or truth"
    )
    run.add_argument("--detector", default="paper", help="vision pipeline: paper or fast")
    run.add_argument(
        "--calibration", type=Path, help="pixel-to-arm model JSON (default: simulator calibration)"
    )
    run.add_argument("--planner", default="fixed")
    run.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    run.add_argument("--episodes", type=int, default=1)
    run.add_argument("--out", type=Path, help="output directory (default runs/<timestamp>/)")
    run.add_argument("--video", type=Path, help="write an animated GIF of the first episode")
    run.add_argument("--picture", type=Path, help="write a PNG of the first episode's result")
    run.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    run.add_argument("--gui", action="store_true", help="open a PyBullet window (needs a display)")
    run.add_argument("--tolerance-mm", type=float, default=10.0)
    run.add_argument("--tolerance-deg", type=float, default=10.0)
    run.set_defaults(handler=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.runs import RunRequest, run_and_report

    if args.episodes < 1:
        raise ConfigError(f"--episodes must be at least 1, got {args.episodes}")
    if args.video is not None and args.video.suffix.lower() != ".gif":
        raise ConfigError(f"--video must name a .gif file, got {args.video}")
    if args.picture is not None and args.picture.suffix.lower() != ".png":
        raise ConfigError(f"--picture must name a .png file, got {args.picture}")
    request = RunRequest(
        structure=args.structure,
        robot=args.robot,
        state=args.state,
        planner=args.planner,
        detector=args.detector,
        calibration=args.calibration,
        seed=args.seed,
        episodes=args.episodes,
        out=args.out,
        video=args.video,
        picture=args.picture,
        gui=args.gui,
        tolerance_mm=args.tolerance_mm,
        tolerance_deg=args.tolerance_deg,
    )
    with json_stdout(args.json) as out:
        report = run_and_report(request, quiet=args.json)
        if args.json:
            out.write(json.dumps(report) + "\n")
    return 0


def _add_detect(sub) -> None:
    det = sub.add_parser("detect", help="find blocks in a top-down image")
    det.add_argument("image", type=Path)
    det.add_argument("--fast", action="store_true", help="the fast variant (video rate)")
    det.add_argument("--overlay", type=Path, help="write the image with outlines as PNG")
    det.add_argument("--json", action="store_true")
    det.set_defaults(handler=cmd_detect)


def cmd_detect(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.vision import detect_report, write_overlay
    from assemblyrl.vision import DetectParams, detect, load_image

    if args.overlay is not None and args.overlay.suffix.lower() != ".png":
        raise ConfigError(f"--overlay must name a .png file, got {args.overlay}")
    image = load_image(args.image)
    result = detect(image, DetectParams(method="fast" if args.fast else "paper"))
    if args.overlay is not None:
        write_overlay(image, result, args.overlay)
    report = detect_report(args.image, result)
    if args.json:
        print(json.dumps(report))
    else:
        print(f"{len(result.detections)} blocks, {len(result.rejected)} contours rejected")
        for i, d in enumerate(report["detections"]):
            print(f"  {i}: centre {d['center_px']} px, yaw {d['yaw_deg']} deg, {d['area_px']} px²")
        for r in report["rejected"]:
            print(f"  rejected at {r['center_px']}: {r['reason']}")
    return 0


def _add_calibrate(sub) -> None:
    cal = sub.add_parser("calibrate", help="fit the pixel-to-arm grasp-point regression")
    cal.add_argument("--samples", type=int, default=50, help="simulated demonstrations")
    cal.add_argument("--seed", type=int, default=0)
    cal.add_argument("--robot", default="panda")
    cal.add_argument("--fast", action="store_true", help="detect with the fast variant")
    cal.add_argument("--demos", type=Path, help="CSV of your own demonstrations instead")
    cal.add_argument("--model", default="linear", help="model saved to --out: linear, homography")
    cal.add_argument("--out", type=Path, help="save the model JSON here")
    cal.add_argument("--plot", type=Path, help="folder for the per-axis plots (PNG)")
    cal.add_argument("--save-demos", type=Path, help="save the demonstrations as CSV")
    cal.add_argument("--json", action="store_true")
    cal.set_defaults(handler=cmd_calibrate)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.vision import CalibrateRequest, run_calibration

    request = CalibrateRequest(
        samples=args.samples,
        seed=args.seed,
        robot=args.robot,
        method="fast" if args.fast else "paper",
        demos=args.demos,
        model=args.model,
        out=args.out,
        plot=args.plot,
        save_demos=args.save_demos,
    )
    with json_stdout(args.json) as out:
        report = run_calibration(request)
        out.write(json.dumps(report) + "\n" if args.json else _calibration_text(report))
    return 0


def _calibration_text(report: dict) -> str:
    lines = [f"{report['samples']} demonstrations ({report['source']})"]
    for kind in ("linear", "homography"):
        m = report[kind]
        lines.append(
            f"{kind:10s} R² x {m['r2_x']:.6f}  y {m['r2_y']:.6f}  held-out error mean "
            f"{m['holdout_mean_error_mm']:.2f} mm, max {m['holdout_max_error_mm']:.2f} mm"
        )
    lines += [f"wrote {path}" for path in report["written"]]
    return "\n".join(lines) + "\n"


def _add_plan(sub) -> None:
    plan = sub.add_parser("plan", help="plan an assembly sequence on the learned cost model")
    plan.add_argument("--structure", default="tower")
    plan.add_argument("--seed", type=int, default=0, help="the layout, as `run --seed`")
    plan.add_argument("--planner", default="qlearning")
    plan.add_argument("--robot", default="panda")
    plan.add_argument("--json", action="store_true")
    plan.set_defaults(handler=cmd_plan)


def cmd_plan(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.sequencing import plan_report
    from assemblyrl.structures import resolve_structure

    structure = resolve_structure(args.structure)
    with json_stdout(args.json) as out:
        report = plan_report(structure, args.seed, args.planner, args.robot)
        if args.json:
            out.write(json.dumps(report) + "\n")
        else:
            steps = ", ".join(f"{b}->{s}" for b, s in report["order"])
            optimum = report["optimal_cost_timesteps"]
            out.write(
                f"{report['planner']}: {steps}\ncost {report['cost_timesteps']:.0f} timesteps"
                + (f", optimum {optimum:.0f} ({report['gap_percent']:+.2f}%)" if optimum else "")
                + "\n"
            )
    return 0


def _add_train(sub) -> None:
    train = sub.add_parser("train", help="train Q-learning on the learned cost model")
    train.add_argument("--structure", default="tower")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--episodes", type=int, default=None)
    train.add_argument("--robot", default="panda")
    train.add_argument("--out", type=Path, help="directory (default runs/<timestamp>/)")
    train.add_argument("--json", action="store_true")
    train.set_defaults(handler=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.sequencing import TrainRequest, train
    from assemblyrl.outputs import default_run_dir
    from assemblyrl.structures import resolve_structure

    request = TrainRequest(
        structure=resolve_structure(args.structure),
        seed=args.seed,
        robot=args.robot,
        out=args.out or default_run_dir(),
        **({} if args.episodes is None else {"episodes": args.episodes}),
    )
    with json_stdout(args.json) as out:
        report = train(request)
        out.write(
            json.dumps(report) + "\n"
            if args.json
            else f"{report['episodes']} episodes ({report['stop_reason']}): cost "
            f"{report['cost_timesteps']:.0f}, optimum {report['optimal_cost_timesteps']}; "
            f"Q-table, learning curve and log in {report['out']}\n"
        )
    return 0


def _add_compare(sub) -> None:
    cmp = sub.add_parser("compare", help="every planner on the same layouts, executed in sim")
    cmp.add_argument("--structure", default="tower")
    cmp.add_argument("--layouts", type=int, default=5)
    cmp.add_argument("--seed", type=int, default=0, help="first layout's seed")
    cmp.add_argument("--planners", default="optimal,qlearning,greedy,fixed,random")
    cmp.add_argument("--robot", default="panda")
    cmp.add_argument("--out", type=Path, help="write the JSON report here")
    cmp.add_argument("--json", action="store_true")
    cmp.set_defaults(handler=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.sequencing import compare
    from assemblyrl.outputs import atomic_write_json
    from assemblyrl.structures import resolve_structure

    if args.layouts < 1:
        raise ConfigError(f"--layouts must be at least 1, got {args.layouts}")
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    seeds = range(args.seed, args.seed + args.layouts)
    with json_stdout(args.json) as out:
        report = compare(resolve_structure(args.structure), seeds, planners, args.robot)
        if args.out is not None:
            atomic_write_json(args.out, report)
        out.write(json.dumps(report) + "\n" if args.json else _compare_text(report))
    return 0


def _compare_text(report: dict) -> str:
    lines = [f"{report['structure']}: planner, success, model / executed timesteps (means)"]
    for planner, s in report["summary"].items():
        extra = ""
        if "max_gap_to_optimal_percent" in s:
            extra = (
                f", worst gap to optimum {s['max_gap_to_optimal_percent']:.2f}%, "
                f"optimal saves {s['optimal_saves_percent']:.1f}% of its time"
            )
        lines.append(
            f"  {planner:10s} {s['success_rate']:.2f}  {s['mean_model_timesteps']:.1f} / "
            f"{s['mean_executed_timesteps']:.1f}{extra}"
        )
    return "\n".join(lines) + "\n"


COMMANDS: list[Callable] = [
    _add_run,
    _add_detect,
    _add_calibrate,
    _add_plan,
    _add_train,
    _add_compare,
]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="assemblyrl", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `assemblyrl` console script."""
    try:
        args = build_parser().parse_args(argv)
        return args.handler(args)
    except AssemblyError as exc:
        print(f"assemblyrl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # `assemblyrl ... | head`: the reader left, nothing to report
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("assemblyrl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())

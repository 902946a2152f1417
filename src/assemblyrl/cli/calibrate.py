"""`assemblyrl calibrate`: fit the pixel-to-arm regression (`CalibrateRequest`) from simulated
demonstrations, your own, or ones collected on a real Gen3."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from assemblyrl.cli.common import (
    Option,
    add_kortex,
    add_safety,
    add_shared,
    add_speed_scale,
    names,
    refuse_others,
    report,
    workspace,
)


def add(sub) -> None:
    from assemblyrl.sim.robots import ARMS
    from assemblyrl.vision.calibrate import MODEL_KINDS

    cal = sub.add_parser("calibrate", help="fit the pixel-to-arm grasp-point regression")
    cal.add_argument("--samples", type=int, help="simulated demonstrations (default: 50)")
    cal.add_argument("--fast", action="store_true", help="detect with the fast variant")
    cal.add_argument("--demos", type=Path, help="CSV of your own demonstrations instead")
    cal.add_argument("--model", default="linear", help=f"saved to --out: {names(MODEL_KINDS)}")
    cal.add_argument("--plot", type=Path, help="folder for the per-axis plots (PNG)")
    cal.add_argument("--save-demos", type=Path, help="save the demonstrations as CSV")
    add_shared(
        cal,
        robot=Option(f"one of: {names(ARMS)}", "panda"),
        seed=Option("demonstration layouts, hold-out split"),
        out=Option("save the model JSON here"),
    )
    add_kortex(cal)
    add_speed_scale(cal, None, " (kortex; default: 0.3)")
    add_safety(cal)
    cal.set_defaults(handler=command)


def command(args: argparse.Namespace) -> int:
    from assemblyrl.errors import ConfigError
    from assemblyrl.experiments.vision import CalibrateRequest, run_calibration

    if args.backend not in ("sim", "kortex"):
        raise ConfigError(f"unknown --backend {args.backend!r}; choose from: sim, kortex")
    if args.backend == "kortex":
        return _on_arm(args)
    sim_only = {"robot_ip": None, "username": None, "password": None, "workspace": None}
    refuse_others(args, "sim", {**sim_only, "table_z": None, "action_timeout": None})
    if args.speed_scale is not None:
        raise ConfigError("--speed-scale does not apply to simulated demonstrations")
    request = CalibrateRequest(
        samples=args.samples,
        seed=args.seed,
        robot=args.robot,
        method="fast" if args.fast else None,
        demos=args.demos,
        model=args.model,
        out=args.out,
        plot=args.plot,
        save_demos=args.save_demos,
    )
    return report(args, lambda: run_calibration(request), text)


def _on_arm(args: argparse.Namespace) -> int:
    """The paper's demonstrations collected on the real Gen3, guided in the terminal."""
    from assemblyrl.backends.kortex import Credentials, KortexManipulator, load_api
    from assemblyrl.errors import ConfigError
    from assemblyrl.experiments.live import DEFAULT_SPEED_SCALE, collect_on_arm
    from assemblyrl.experiments.vision import CalibrateRequest, run_calibration

    api = load_api()
    if args.robot_ip is None:
        raise ConfigError("--backend kortex needs --robot-ip IP (the arm's address)")
    refuse_others(args, "kortex", {"demos": None, "fast": False})
    request = CalibrateRequest(
        samples=args.samples,
        seed=args.seed,
        robot="kinova",
        model=args.model,
        out=args.out,
        plot=args.plot,
        save_demos=args.save_demos,
    )
    credentials = Credentials.resolve(args.username, args.password, os.environ)
    scale = DEFAULT_SPEED_SCALE if args.speed_scale is None else args.speed_scale
    timeout = 30.0 if args.action_timeout is None else args.action_timeout
    arm = KortexManipulator(
        args.robot_ip, credentials, workspace(args), scale, timeout=timeout, api=api
    )

    def work() -> dict:
        with arm:
            say = (lambda line: print(line, file=sys.stderr)) if args.json else print
            demos = collect_on_arm(arm, request.n_samples, say=say)
        return run_calibration(request, (demos, f"the Gen3 at {args.robot_ip}"))

    return report(args, work, text)


def text(result: dict) -> str:
    lines = [f"{result['samples']} demonstrations ({result['source']})"]
    for kind in ("linear", "homography"):
        m = result[kind]
        lines.append(
            f"{kind:10s} R² x {m['r2_x']:.6f}  y {m['r2_y']:.6f}  held-out error mean "
            f"{m['holdout_mean_error_mm']:.2f} mm, max {m['holdout_max_error_mm']:.2f} mm"
        )
    lines += [f"wrote {path}" for path in result["written"]]
    return "\n".join(lines) + "\n"

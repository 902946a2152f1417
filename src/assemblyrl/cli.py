"""`assemblyrl`: the command line.

Every subcommand is a function registered in `COMMANDS`. Each builds its stage's request, which
checks its own options before any work starts; a user mistake (`AssemblyError`, a bad option,
an output that cannot be written) prints one line on stderr and exits with code 2, a harmless
oddity one warning line. Ctrl-C or SIGTERM stops a command with exit code 130; `run` keeps the
episodes it finished.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

from assemblyrl.errors import ArmFault, AssemblyError, AssemblyWarning

EXIT_FAULT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class _HelpWithDefaults(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's defaults in help, but not "None", "False", or one the help already says."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default is None or action.default is False or "default" in text:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit code 2)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpWithDefaults)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        from assemblyrl.errors import ConfigError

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


def _report(args: argparse.Namespace, work: Callable[[], dict], text: Callable[[dict], str]) -> int:
    """Do a command's work and print its report: one strict JSON object with --json (stdout
    then holds nothing else), else `text` of it (nothing where that is empty)."""
    from assemblyrl.outputs import dumps

    with json_stdout(args.json) as out:
        report = work()
        line = dumps(report) if args.json else text(report).rstrip("\n")
        if line:
            out.write(line + "\n")
    return 0


def _names(registry) -> str:
    return ", ".join(registry)


def _add_speed_scale(parser, default: float | None = 1.0, extra: str = "") -> None:
    parser.add_argument(
        "--speed-scale",
        type=float,
        default=default,
        help="multiply every speed, acceleration and jerk limit by this (0.01 <= F <= 1)" + extra,
    )


def _add_kortex(parser) -> None:
    """The real arm's options (`--backend kortex`)."""
    parser.add_argument(
        "--backend", default="sim", help="sim, or kortex: a real Kinova Gen3 through Kortex"
    )
    parser.add_argument("--robot-ip", help="the Gen3's address (kortex)")
    parser.add_argument("--username", help="Kortex user (kortex; else ASSEMBLYRL_KORTEX_USER)")
    parser.add_argument(
        "--password", help="Kortex password (kortex; else ASSEMBLYRL_KORTEX_PASSWORD)"
    )


def _add_safety(parser) -> None:
    """The real arm's safety limits."""
    parser.add_argument(
        "--workspace",
        help="kortex: XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX the tool point stays in (m, the arm's base "
        "frame; default: 0.15,0.70,-0.45,0.40,0.00,0.45)",
    )
    parser.add_argument(
        "--table-z", type=float, help="kortex: the table's height (m, base frame; default 0)"
    )
    parser.add_argument(
        "--action-timeout", type=float, help="kortex: stop the arm after an action this long (30 s)"
    )


def _workspace(args: argparse.Namespace):
    """The safety box and table of `--workspace` / `--table-z` (defaults where not given)."""
    from assemblyrl.backends.kortex import Workspace

    workspace = Workspace()
    if args.workspace is not None:
        box = _numbers(args.workspace, 6, "--workspace")
        workspace = Workspace(box[0::2], box[1::2], workspace.table_z)
    if args.table_z is not None:
        workspace = Workspace(workspace.low, workspace.high, args.table_z)
    return workspace


#: options only the real arm takes, and their defaults (given otherwise: refused)
KORTEX_ONLY = {
    "robot_ip": None,
    "username": None,
    "password": None,
    "dry_run": False,
    "workspace": None,
    "table_z": None,
    "action_timeout": None,
}
#: options only the simulator takes, and their defaults
SIM_ONLY = {
    "pick_area": None,
    "video": None,
    "picture": None,
    "trace": None,
    "gui": False,
    "inject": (),
    "fault_rate": None,
    "episodes": 1,
    "motion": "optimal",
    "detector": None,
    "cost": None,
}


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _refuse_others(args: argparse.Namespace, backend: str, options: dict) -> None:
    from assemblyrl.errors import ConfigError

    for name, default in options.items():
        if getattr(args, name, default) != default:
            raise ConfigError(f"{_flag(name)} does not apply to --backend {backend}")


def _numbers(text: str, count: int, option: str) -> tuple[float, ...]:
    from assemblyrl.errors import ConfigError

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise ConfigError(f"{option} takes {count} comma-separated numbers, not {text!r}")
    return values


def _add_run(sub) -> None:
    from assemblyrl.faults import FAULT_KINDS
    from assemblyrl.perception import SOURCE_NAMES
    from assemblyrl.planning.registry import PLANNERS
    from assemblyrl.sim.clock import PROFILES
    from assemblyrl.sim.robots import ARMS
    from assemblyrl.vision.detect import METHODS

    run = sub.add_parser("run", help="assemble a structure in simulation or on a real Gen3")
    run.add_argument("--structure", default="tower", help="tower, wall, tower:N, wall:LxC, FILE")
    run.add_argument("--robot", help=f"one of: {_names(ARMS)} (default: panda; kortex: kinova)")
    run.add_argument(
        "--state",
        help=f"where block poses come from: {', '.join(SOURCE_NAMES)} (default: vision)",
    )
    run.add_argument(
        "--detector", help=f"vision pipeline: {_names(METHODS)} (default: paper; vision only)"
    )
    run.add_argument(
        "--calibration",
        type=Path,
        help="pixel-to-arm model JSON (default: simulator calibration; vision only)",
    )
    run.add_argument(
        "--planner",
        help=f"one of: {_names(PLANNERS)} (default: the paper's qlearning on the measured "
        "costs; kortex: fixed, as there is no cost lab on the arm)",
    )
    _add_planning(run)
    run.add_argument("--seed", type=int, default=0, help="seed of the first episode (>= 0)")
    run.add_argument("--episodes", type=int, default=1, help="episodes, seeds S, S+1, ...")
    run.add_argument("--out", type=Path, help="output folder (default: a new runs/<timestamp>/)")
    run.add_argument(
        "--overwrite", action="store_true", help="reuse a non-empty --out (its run files go)"
    )
    run.add_argument("--video", type=Path, help="write an animated GIF of the first episode")
    run.add_argument("--picture", type=Path, help="write a PNG of the first episode's result")
    run.add_argument(
        "--trace",
        type=Path,
        help="write the first episode's joints and finger opening per physics step (CSV)",
    )
    run.add_argument(
        "--motion",
        default="optimal",
        help=f"motion profile: {_names(PROFILES)}",
    )
    _add_speed_scale(run, None, " (default: 1; kortex: 0.3)")
    run.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    run.add_argument("--gui", action="store_true", help="open a PyBullet window (needs a display)")
    run.add_argument("--tolerance-mm", type=float, default=10.0, help="per-block position")
    run.add_argument("--tolerance-deg", type=float, default=10.0, help="per-block yaw")
    run.add_argument(
        "--inject",
        type=_fault_list,
        default=(),
        help=f"faults to inject, comma-separated: {_names(FAULT_KINDS)}",
    )
    run.add_argument(
        "--fault-rate", type=float, help="chance of each fault at each chance it has (0.2)"
    )
    run.add_argument(
        "--no-inspect",
        action="store_true",
        help="the paper's open loop: no look at each placed block, no recovery",
    )
    _add_kortex(run)
    run.add_argument(
        "--dry-run",
        action="store_true",
        help="kortex: connect, read the arm, print the poses it would send; move nothing",
    )
    _add_safety(run)
    run.set_defaults(handler=cmd_run)


def _fault_list(text: str) -> tuple[str, ...]:
    return tuple(kind.strip() for kind in text.split(",") if kind.strip())


def cmd_run(args: argparse.Namespace) -> int:
    from assemblyrl.errors import ConfigError
    from assemblyrl.experiments.runs import RunRequest, run_and_report

    if args.backend == "kortex":
        return _run_on_arm(args)
    if args.backend != "sim":
        raise ConfigError(f"unknown --backend {args.backend!r}; choose from: sim, kortex")
    _refuse_others(args, "sim", KORTEX_ONLY)
    request = RunRequest(
        structure=args.structure,
        robot=args.robot or "panda",
        state=args.state or "vision",
        planner=args.planner or "qlearning",
        time_limit=args.time_limit,
        policy=args.policy,
        cost=args.cost,
        detector=args.detector,
        calibration=args.calibration,
        seed=args.seed,
        episodes=args.episodes,
        out=args.out,
        overwrite=args.overwrite,
        video=args.video,
        picture=args.picture,
        trace=args.trace,
        motion=args.motion,
        speed_scale=1.0 if args.speed_scale is None else args.speed_scale,
        gui=args.gui,
        tolerance_mm=args.tolerance_mm,
        tolerance_deg=args.tolerance_deg,
        inject=args.inject,
        fault_rate=args.fault_rate,
        inspect=not args.no_inspect,
        pick_area=args.pick_area,
    )
    # without --json the run prints its own table as it ends
    return _report(args, lambda: run_and_report(request, quiet=args.json).to_json(), lambda _: "")


def _run_on_arm(args: argparse.Namespace) -> int:
    from assemblyrl.backends.kortex import load_api
    from assemblyrl.errors import ConfigError
    from assemblyrl.experiments.live import DEFAULT_SPEED_SCALE, LiveRequest, describe, run_on_arm

    load_api()  # no kortex_api: say how to install it, before anything else
    _refuse_others(args, "kortex", SIM_ONLY)
    if args.robot not in (None, "kinova"):
        raise ConfigError("--backend kortex drives a Kinova Gen3: --robot must be kinova")
    if args.state not in (None, "vision"):
        raise ConfigError("--backend kortex sees through its camera: --state must be vision")
    if args.robot_ip is None:
        raise ConfigError("--backend kortex needs --robot-ip IP (the arm's address)")
    workspace = _workspace(args)
    request = LiveRequest(
        robot_ip=args.robot_ip,
        structure=args.structure,
        planner=args.planner or "fixed",
        time_limit=args.time_limit,
        policy=args.policy,
        calibration=args.calibration,
        speed_scale=DEFAULT_SPEED_SCALE if args.speed_scale is None else args.speed_scale,
        workspace=workspace,
        seed=args.seed,
        out=args.out,
        overwrite=args.overwrite,
        dry_run=args.dry_run,
        tolerance_mm=args.tolerance_mm,
        tolerance_deg=args.tolerance_deg,
        timeout_s=30.0 if args.action_timeout is None else args.action_timeout,
        inspect=not args.no_inspect,
    )
    return _report(
        args,
        lambda: run_on_arm(request, args.username, args.password).to_json(),
        describe,
    )


def _add_detect(sub) -> None:
    det = sub.add_parser("detect", help="find blocks in a top-down image")
    det.add_argument("image", type=Path, help="a top-down image (PNG, JPEG, BMP, TIFF)")
    det.add_argument("--fast", action="store_true", help="the fast variant (video rate)")
    det.add_argument("--overlay", type=Path, help="write the image with outlines as PNG")
    det.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    det.set_defaults(handler=cmd_detect)


def cmd_detect(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.vision import DetectRequest, run_detect

    request = DetectRequest(args.image, "fast" if args.fast else "paper", args.overlay)
    return _report(args, lambda: run_detect(request), _detect_text)


def _detect_text(report: dict) -> str:
    found = report["detections"]
    lines = [f"{len(found)} blocks, {len(report['rejected'])} contours rejected"]
    for d in found:
        lines.append(
            f"  {d['id']}: centre {d['center_px']} px, yaw {d['yaw_deg']} deg, {d['area_px']} px²"
        )
    lines += [f"  rejected at {r['center_px']}: {r['reason']}" for r in report["rejected"]]
    lines += [f"wrote {path}" for path in report["written"]]
    return "\n".join(lines)


def _add_calibrate(sub) -> None:
    from assemblyrl.sim.robots import ARMS
    from assemblyrl.vision.calibrate import MODEL_KINDS

    cal = sub.add_parser("calibrate", help="fit the pixel-to-arm grasp-point regression")
    cal.add_argument("--samples", type=int, help="simulated demonstrations (default: 50)")
    cal.add_argument("--seed", type=int, default=0, help="demonstration layouts, hold-out split")
    cal.add_argument("--robot", default="panda", help=f"one of: {_names(ARMS)}")
    cal.add_argument("--fast", action="store_true", help="detect with the fast variant")
    cal.add_argument("--demos", type=Path, help="CSV of your own demonstrations instead")
    cal.add_argument("--model", default="linear", help=f"saved to --out: {_names(MODEL_KINDS)}")
    cal.add_argument("--out", type=Path, help="save the model JSON here")
    cal.add_argument("--plot", type=Path, help="folder for the per-axis plots (PNG)")
    cal.add_argument("--save-demos", type=Path, help="save the demonstrations as CSV")
    cal.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    _add_kortex(cal)
    _add_speed_scale(cal, None, " (kortex; default: 0.3)")
    _add_safety(cal)
    cal.set_defaults(handler=cmd_calibrate)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from assemblyrl.errors import ConfigError
    from assemblyrl.experiments.vision import CalibrateRequest, run_calibration

    if args.backend not in ("sim", "kortex"):
        raise ConfigError(f"unknown --backend {args.backend!r}; choose from: sim, kortex")
    if args.backend == "kortex":
        return _calibrate_on_arm(args)
    sim_only = {"robot_ip": None, "username": None, "password": None, "workspace": None}
    _refuse_others(args, "sim", {**sim_only, "table_z": None, "action_timeout": None})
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
    return _report(args, lambda: run_calibration(request), _calibration_text)


def _calibrate_on_arm(args: argparse.Namespace) -> int:
    """The paper's demonstrations collected on the real Gen3, guided in the terminal."""
    from assemblyrl.backends.kortex import Credentials, KortexManipulator, load_api
    from assemblyrl.errors import ConfigError
    from assemblyrl.experiments.live import DEFAULT_SPEED_SCALE, collect_on_arm
    from assemblyrl.experiments.vision import CalibrateRequest, run_calibration

    api = load_api()
    if args.robot_ip is None:
        raise ConfigError("--backend kortex needs --robot-ip IP (the arm's address)")
    _refuse_others(args, "kortex", {"demos": None, "fast": False})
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
        args.robot_ip, credentials, _workspace(args), scale, timeout=timeout, api=api
    )

    def work() -> dict:
        with arm:
            say = (lambda text: print(text, file=sys.stderr)) if args.json else print
            demos = collect_on_arm(arm, request.n_samples, say=say)
        return run_calibration(request, (demos, f"the Gen3 at {args.robot_ip}"))

    return _report(args, work, _calibration_text)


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


#: the planning options `run` and `plan` share: flag -> argparse settings
PLANNING_OPTIONS = {
    "--time-limit": {
        "type": float,
        "help": "certified planner: seconds per plan; the best plan and bound by then "
        "(default: 60)",
    },
    "--policy": {
        "type": Path,
        "help": "policy planner: the trained policy file (default: the one shipped with "
        "assemblyrl)",
    },
    "--cost": {
        "help": "what cost-aware planners plan on: measured (in the cost lab, per scene) or "
        "learned (predicted from geometry; no measuring) (default: measured)",
    },
    "--pick-area": {
        "metavar": "CX,CY,SX,SY",
        "help": "where the loose blocks lie: centre and size in metres, within the arm's reach "
        "(default: --pick-area=-0.2,-0.2,0.36,0.27: with '=' before a minus); blocks that "
        "do not fit come in batches, a refill between them",
    },
}


def _add_planning(parser) -> None:
    for flag, settings in PLANNING_OPTIONS.items():
        parser.add_argument(flag, **settings)


def _add_plan(sub) -> None:
    from assemblyrl.planning.registry import PLANNERS
    from assemblyrl.sim.robots import ARMS

    plan = sub.add_parser("plan", help="plan an assembly sequence on the learned cost model")
    plan.add_argument("--structure", default="tower", help="tower, wall, tower:N, wall:LxC, FILE")
    plan.add_argument("--seed", type=int, default=0, help="the layout, as `run --seed`")
    plan.add_argument("--planner", default="qlearning", help=f"one of: {_names(PLANNERS)}")
    _add_planning(plan)
    plan.add_argument("--robot", default="panda", help=f"one of: {_names(ARMS)}")
    _add_speed_scale(plan)
    plan.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    plan.set_defaults(handler=cmd_plan)


def cmd_plan(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.sequencing import PlanRequest, plan_report

    request = PlanRequest(
        args.structure,
        args.seed,
        args.planner,
        args.robot,
        args.speed_scale,
        args.time_limit,
        args.cost,
        args.policy,
        args.pick_area,
    )
    return _report(args, lambda: plan_report(request), _plan_text)


def _plan_text(report: dict) -> str:
    steps = ", ".join(f"{b}->{s}" for b, s in report["order"])
    optimum = report["optimal_cost_timesteps"]
    text = f"{report['planner']}: {steps}\ncost {report['cost_timesteps']:.0f} timesteps"
    if report["proven_optimal"]:
        text += " (proven optimal)"
    elif report.get("lower_bound_timesteps") is not None:
        bound, gap = report["lower_bound_timesteps"], 100 * report["gap"]
        text += f", lower bound {bound:.1f} (gap {gap:.2f}%)"
    if optimum:
        text += f", optimum {optimum:.0f} ({report['gap_percent']:+.2f}%)"
    if len(report["batches"]) > 1:
        costs = " + ".join(f"{b['cost_timesteps']:.0f}" for b in report["batches"])
        text += f"\nin {len(report['batches'])} batches (a refill between): {costs}"
    failed = report.get("cost_failures") or []
    if failed:
        text += f"\n{len(failed)} segment(s) failed in the cost lab; see the warnings above"
    return text + "\n"


#: what `train` trains, and the options of that planner only, with their unset values
TRAIN_ONLY = {
    "qlearning": {"structure": None, "episodes": None, "robot": None, "speed_scale": None},
    "policy": {"timesteps": None, "resume": False},
}


def _add_train(sub) -> None:
    from assemblyrl.sim.robots import ARMS

    train = sub.add_parser(
        "train",
        help="train Q-learning on the learned cost model, or the neural policy across structures",
    )
    train.add_argument(
        "--planner",
        default="qlearning",
        help=f"what to train: {', '.join(TRAIN_ONLY)} (default: qlearning)",
    )
    train.add_argument(
        "--structure", help="qlearning: tower, wall, tower:N, wall:LxC, FILE (default: tower)"
    )
    train.add_argument("--seed", type=int, default=0, help="the layout, as `run --seed`")
    train.add_argument(
        "--episodes",
        type=int,
        help="qlearning: most episodes; it stops earlier once the plan is stable (default: 25000)",
    )
    train.add_argument(
        "--timesteps", type=int, help="policy: training steps in all (default: 300000)"
    )
    train.add_argument(
        "--resume", action="store_true", help="policy: go on from the checkpoint in --out"
    )
    train.add_argument("--robot", help=f"qlearning: one of: {_names(ARMS)} (default: panda)")
    train.add_argument("--out", type=Path, help="output folder (default: a new runs/<timestamp>/)")
    train.add_argument(
        "--overwrite", action="store_true", help="reuse a non-empty --out (its files go)"
    )
    _add_speed_scale(train, None, " (qlearning; default: 1)")
    train.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    train.set_defaults(handler=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    from assemblyrl.errors import ConfigError

    if args.planner not in TRAIN_ONLY:
        raise ConfigError(
            f"train --planner {args.planner!r}: choose one of: {', '.join(TRAIN_ONLY)}"
        )
    for other, options in TRAIN_ONLY.items():
        for name, unset in options.items():
            if other != args.planner and getattr(args, name) != unset:
                raise ConfigError(f"{_flag(name)} does not apply to train --planner {args.planner}")
    if args.planner == "policy":
        return _train_policy(args)
    from assemblyrl.experiments.sequencing import TrainRequest, train

    request = TrainRequest(
        structure=args.structure or "tower",
        seed=args.seed,
        robot=args.robot or "panda",
        out=args.out,
        overwrite=args.overwrite,
        speed_scale=1.0 if args.speed_scale is None else args.speed_scale,
        **({} if args.episodes is None else {"episodes": args.episodes}),
    )
    return _report(args, lambda: train(request), _train_text)


def _train_policy(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.policy import PolicyTrainRequest, train_policy

    request = PolicyTrainRequest(
        out=args.out,
        seed=args.seed,
        resume=args.resume,
        overwrite=args.overwrite,
        **({} if args.timesteps is None else {"timesteps": args.timesteps}),
    )
    return _report(args, lambda: train_policy(request), _policy_text)


def _train_text(report: dict) -> str:
    return (
        f"{report['episodes']} episodes ({report['stop_reason']}): cost "
        f"{report['cost_timesteps']:.0f}, optimum {report['optimal_cost_timesteps']}; "
        f"Q-table, learning curve and log in {report['out']}"
    )


def _policy_text(report: dict) -> str:
    gain = report["recent_percent_below_greedy"]
    shown = "n/a" if gain is None else f"{gain:+.2f}%"
    return (
        f"{report['timesteps']} steps, {report['episodes']} episodes, {report['seconds']:.0f} s; "
        f"last episodes {shown} below greedy's cost; policy {report['policy_file']}, "
        f"checkpoint, learning curve and report in {report['out']}"
    )


def _add_baseline(sub) -> None:
    from assemblyrl.baselines.settings import ALGORITHMS
    from assemblyrl.envs import ROBOT_NAMES, STRUCTURE_NAMES

    base = sub.add_parser(
        "baseline", help="train and evaluate a low-level DDPG/TD3/SAC/TQC + HER agent"
    )
    base.add_argument("--algo", required=True, help=f"one of: {_names(ALGORITHMS)}")
    base.add_argument("--structure", default="tower", help=f"one of: {_names(STRUCTURE_NAMES)}")
    base.add_argument("--robot", default="panda", help=f"one of: {_names(ROBOT_NAMES)}")
    base.add_argument("--timesteps", type=int, default=100_000, help="training steps in all")
    base.add_argument("--n-envs", type=int, default=1, help="parallel envs (subprocesses if > 1)")
    base.add_argument("--seed", type=int, default=0, help="seed of the learner and the envs")
    base.add_argument(
        "--eval-episodes", type=int, default=50, help="held-out layouts evaluated after training"
    )
    base.add_argument(
        "--checkpoint-every", type=int, default=10_000, help="save model and buffer every N steps"
    )
    base.add_argument("--out", type=Path, help="output folder (default: a new runs/<timestamp>/)")
    base.add_argument(
        "--resume", action="store_true", help="go on from the last checkpoint in --out"
    )
    base.add_argument(
        "--overwrite", action="store_true", help="reuse a non-empty --out (its run files go)"
    )
    base.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    base.set_defaults(handler=cmd_baseline)


def cmd_baseline(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.baseline import BaselineRequest, run_baseline

    request = BaselineRequest(
        algo=args.algo,
        structure=args.structure,
        robot=args.robot,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        eval_episodes=args.eval_episodes,
        out=args.out,
        resume=args.resume,
        checkpoint_every=args.checkpoint_every,
        overwrite=args.overwrite,
    )
    return _report(args, lambda: run_baseline(request).to_json(), _baseline_text)


def _baseline_text(report: dict) -> str:
    from assemblyrl.experiments.baseline import BaselineReport

    return BaselineReport(**report).text()


def _add_compare(sub) -> None:
    from assemblyrl.planning.registry import PLANNERS
    from assemblyrl.sim.robots import ARMS

    cmp = sub.add_parser("compare", help="every planner on the same layouts, executed in sim")
    cmp.add_argument("--structure", default="tower", help="tower, wall, tower:N, wall:LxC, FILE")
    cmp.add_argument("--layouts", type=int, default=5, help="layouts (seeds S, S+1, ...)")
    cmp.add_argument("--seed", type=int, default=0, help="first layout's seed")
    cmp.add_argument(
        "--planners",
        default="optimal,qlearning,greedy,fixed,random",
        help=f"comma-separated, from: {_names(PLANNERS)}",
    )
    cmp.add_argument("--robot", default="panda", help=f"one of: {_names(ARMS)}")
    cmp.add_argument("--out", type=Path, help="write the JSON report here")
    cmp.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    _add_speed_scale(cmp)
    cmp.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    cmp.set_defaults(handler=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.sequencing import CompareRequest, compare

    request = CompareRequest.from_option(
        args.structure,
        args.layouts,
        args.seed,
        args.planners,
        args.robot,
        args.out,
        args.overwrite,
        args.speed_scale,
    )
    return _report(args, lambda: compare(request), _compare_text)


def _compare_text(report: dict) -> str:
    lines = [f"{report['structure']}: planner, success, model / executed timesteps (means)"]
    for planner, s in report["summary"].items():
        extra = ""
        if s.get("max_gap_to_optimal_percent") is not None:
            extra = f", worst gap to optimum {s['max_gap_to_optimal_percent']:.2f}%"
        if s.get("optimal_saves_percent") is not None:
            extra += f", optimal saves {s['optimal_saves_percent']:.1f}% of its time"
        model = s["mean_model_timesteps"]
        lines.append(
            f"  {planner:10s} {s['success_rate']:.2f}  "
            f"{'n/a' if model is None else f'{model:.1f}'} / "
            f"{s['mean_executed_timesteps']:.1f}{extra}"
        )
    return "\n".join(lines) + "\n"


def _add_bench(sub) -> None:
    from assemblyrl.experiments.bench import BACKENDS

    bench = sub.add_parser(
        "bench", help="the paper's tables from real runs, here or on a Ray cluster"
    )
    bench.add_argument(
        "--quick", action="store_true", help="the small grid (minutes), not the full one (hours)"
    )
    bench.add_argument(
        "--out",
        type=Path,
        help="the bench folder (default runs/bench, or runs/bench-quick); a rerun goes on there",
    )
    bench.add_argument("--backend", default="local", help=f"one of: {_names(BACKENDS)}")
    bench.add_argument("--ray-address", help="a running Ray cluster (default: a local Ray)")
    bench.add_argument(
        "--workers", type=int, help="jobs at once (default: every CPU here or in the cluster)"
    )
    bench.add_argument(
        "--budget",
        type=float,
        metavar="MINUTES",
        help="start no job that would not end within MINUTES (by the mean time of the finished "
        "jobs of its kind); jobs in flight always finish; the rest wait for the next run",
    )
    bench.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: the report from every record in --out, those by other code too",
    )
    bench.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    bench.set_defaults(handler=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.bench import BenchRequest, BenchSummary, bench

    request = BenchRequest(
        quick=args.quick,
        out=args.out,
        backend=args.backend,
        ray_address=args.ray_address,
        workers=args.workers,
        budget_min=args.budget,
        report_only=args.report_only,
    )
    finished: list[BenchSummary] = []

    def work() -> dict:
        finished.append(bench(request))
        return finished[0].to_json()

    _report(args, work, lambda report: BenchSummary(**report).text())
    return 1 if finished[0].failed else 0  # failed jobs are listed in RESULTS.md


COMMANDS: list[Callable] = [
    _add_run,
    _add_detect,
    _add_calibrate,
    _add_plan,
    _add_train,
    _add_compare,
    _add_baseline,
    _add_bench,
]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="assemblyrl", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in COMMANDS:
        add(sub)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    text = " ".join(str(message).split())
    if not issubclass(category, AssemblyWarning):
        text = f"{category.__name__}: {text}"
    print(f"assemblyrl: warning: {text}", file=sys.stderr)


def _terminate(signum, frame) -> None:
    # SIGTERM takes the same path as Ctrl-C: the current episode is abandoned, the rest kept.
    raise KeyboardInterrupt


def _os_error_line(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"cannot write or read {where}{exc.strerror or exc}"


def _reader_left() -> int:
    # Point stdout at /dev/null so the interpreter's final flush does not fail again.
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `assemblyrl` console script."""
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if in_main_thread else None
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            # the command line says every warning of its own, whatever filters its caller set
            warnings.simplefilter("always", AssemblyWarning)
            args = build_parser().parse_args(argv)
            return args.handler(args)
    except AssemblyError as exc:
        print(f"assemblyrl: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USAGE
    except ArmFault as exc:  # the real arm was stopped; its record is written
        print(f"assemblyrl: arm stopped: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_FAULT
    except BrokenPipeError:  # `assemblyrl ... | head`: the reader left, nothing to report
        return _reader_left()
    except SystemExit as exc:  # rich exits 1 itself when stdout's reader has left
        if isinstance(exc.__context__, BrokenPipeError):
            return _reader_left()
        raise
    except OSError as exc:  # a disk that filled up or a folder removed under a running command
        print(f"assemblyrl: error: {_os_error_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        print(f"assemblyrl: {exc if str(exc) else 'interrupted'}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    raise SystemExit(main())

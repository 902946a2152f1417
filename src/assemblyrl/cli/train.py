"""`assemblyrl train`: Q-learning on one scene (`TrainRequest`), or the neural sequencing policy
across structures (`PolicyTrainRequest`)."""

from __future__ import annotations

import argparse

from assemblyrl.cli.common import (
    OUT_FOLDER,
    STRUCTURES,
    Option,
    add_shared,
    add_speed_scale,
    flag,
    names,
    report,
)

#: what `train` trains, and the options of that planner only, with their unset values
TRAIN_ONLY = {
    "qlearning": {"structure": None, "episodes": None, "robot": None, "speed_scale": None},
    "policy": {"timesteps": None, "resume": False},
}


def add(sub) -> None:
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
    add_shared(
        train,
        structure=Option(f"qlearning: {STRUCTURES} (default: tower)"),
        robot=Option(f"qlearning: one of: {names(ARMS)} (default: panda)"),
        seed=Option("the layout, as `run --seed`"),
        out=Option(OUT_FOLDER),
    )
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
    train.add_argument(
        "--overwrite", action="store_true", help="reuse a non-empty --out (its files go)"
    )
    add_speed_scale(train, None, " (qlearning; default: 1)")
    train.set_defaults(handler=command)


def command(args: argparse.Namespace) -> int:
    from assemblyrl.errors import ConfigError

    if args.planner not in TRAIN_ONLY:
        raise ConfigError(
            f"train --planner {args.planner!r}: choose one of: {', '.join(TRAIN_ONLY)}"
        )
    for other, options in TRAIN_ONLY.items():
        for name, unset in options.items():
            if other != args.planner and getattr(args, name) != unset:
                raise ConfigError(f"{flag(name)} does not apply to train --planner {args.planner}")
    if args.planner == "policy":
        return _policy(args)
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
    return report(args, lambda: train(request), text)


def _policy(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.policy import PolicyTrainRequest, train_policy

    request = PolicyTrainRequest(
        out=args.out,
        seed=args.seed,
        resume=args.resume,
        overwrite=args.overwrite,
        **({} if args.timesteps is None else {"timesteps": args.timesteps}),
    )
    return report(args, lambda: train_policy(request), policy_text)


def text(result: dict) -> str:
    return (
        f"{result['episodes']} episodes ({result['stop_reason']}): cost "
        f"{result['cost_timesteps']:.0f}, optimum {result['optimal_cost_timesteps']}; "
        f"Q-table, learning curve and log in {result['out']}"
    )


def policy_text(result: dict) -> str:
    gain = result["recent_percent_below_greedy"]
    shown = "n/a" if gain is None else f"{gain:+.2f}%"
    return (
        f"{result['timesteps']} steps, {result['episodes']} episodes, {result['seconds']:.0f} s; "
        f"last episodes {shown} below greedy's cost; policy {result['policy_file']}, "
        f"checkpoint, learning curve and report in {result['out']}"
    )

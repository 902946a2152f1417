"""`assemblyrl baseline`: train and evaluate a low-level HER agent (`BaselineRequest`)."""

from __future__ import annotations

import argparse

from assemblyrl.cli.common import OUT_FOLDER, Option, add_shared, names, report


def add(sub) -> None:
    from assemblyrl.baselines.settings import ALGORITHMS
    from assemblyrl.envs import ROBOT_NAMES, STRUCTURE_NAMES

    base = sub.add_parser(
        "baseline", help="train and evaluate a low-level DDPG/TD3/SAC/TQC + HER agent"
    )
    base.add_argument("--algo", required=True, help=f"one of: {names(ALGORITHMS)}")
    add_shared(
        base,
        structure=Option(f"one of: {names(STRUCTURE_NAMES)}", "tower"),
        robot=Option(f"one of: {names(ROBOT_NAMES)}", "panda"),
        seed=Option("seed of the learner and the envs"),
        out=Option(OUT_FOLDER),
    )
    base.add_argument("--timesteps", type=int, default=100_000, help="training steps in all")
    base.add_argument("--n-envs", type=int, default=1, help="parallel envs (subprocesses if > 1)")
    base.add_argument(
        "--eval-episodes", type=int, default=50, help="held-out layouts evaluated after training"
    )
    base.add_argument(
        "--checkpoint-every", type=int, default=10_000, help="save model and buffer every N steps"
    )
    base.add_argument(
        "--resume", action="store_true", help="go on from the last checkpoint in --out"
    )
    base.add_argument(
        "--overwrite", action="store_true", help="reuse a non-empty --out (its run files go)"
    )
    base.set_defaults(handler=command)


def command(args: argparse.Namespace) -> int:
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
    return report(args, lambda: run_baseline(request).to_json(), text)


def text(result: dict) -> str:
    from assemblyrl.experiments.baseline import BaselineReport

    return BaselineReport(**result).text()

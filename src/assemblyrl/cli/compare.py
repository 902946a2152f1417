"""`assemblyrl compare`: every planner on the same layouts, executed in sim (`CompareRequest`)."""

from __future__ import annotations

import argparse

from assemblyrl.cli.common import STRUCTURES, Option, add_shared, add_speed_scale, names, report


def add(sub) -> None:
    from assemblyrl.planning.registry import PLANNERS
    from assemblyrl.sim.robots import ARMS

    cmp = sub.add_parser("compare", help="every planner on the same layouts, executed in sim")
    add_shared(
        cmp,
        structure=Option(STRUCTURES, "tower"),
        robot=Option(f"one of: {names(ARMS)}", "panda"),
        seed=Option("first layout's seed"),
        out=Option("write the JSON report here"),
    )
    cmp.add_argument("--layouts", type=int, default=5, help="layouts (seeds S, S+1, ...)")
    cmp.add_argument(
        "--planners",
        default="optimal,qlearning,greedy,fixed,random",
        help=f"comma-separated, from: {names(PLANNERS)}",
    )
    cmp.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    add_speed_scale(cmp)
    cmp.set_defaults(handler=command)


def command(args: argparse.Namespace) -> int:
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
    return report(args, lambda: compare(request), text)


def text(result: dict) -> str:
    lines = [f"{result['structure']}: planner, success, model / executed timesteps (means)"]
    for planner, s in result["summary"].items():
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

"""`assemblyrl plan`: one planner's sequence on the cost model (`PlanRequest`)."""

from __future__ import annotations

import argparse

from assemblyrl.cli.common import (
    STRUCTURES,
    Option,
    add_planning,
    add_shared,
    add_speed_scale,
    names,
    report,
)


def add(sub) -> None:
    from assemblyrl.planning.registry import PLANNERS
    from assemblyrl.sim.robots import ARMS

    plan = sub.add_parser("plan", help="plan an assembly sequence on the learned cost model")
    add_shared(
        plan,
        structure=Option(STRUCTURES, "tower"),
        robot=Option(f"one of: {names(ARMS)}", "panda"),
        seed=Option("the layout, as `run --seed`"),
    )
    plan.add_argument("--planner", default="qlearning", help=f"one of: {names(PLANNERS)}")
    add_planning(plan)
    add_speed_scale(plan)
    plan.set_defaults(handler=command)


def command(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.sequencing import PlanRequest, plan_report

    request = PlanRequest(
        structure=args.structure,
        seed=args.seed,
        planner=args.planner,
        robot=args.robot,
        speed_scale=args.speed_scale,
        time_limit=args.time_limit,
        cost=args.cost,
        policy=args.policy,
        pick_area=args.pick_area,
    )
    return report(args, lambda: plan_report(request), text)


def text(result: dict) -> str:
    steps = ", ".join(f"{b}->{s}" for b, s in result["order"])
    optimum = result["optimal_cost_timesteps"]
    line = f"{result['planner']}: {steps}\ncost {result['cost_timesteps']:.0f} timesteps"
    if result["proven_optimal"]:
        line += " (proven optimal)"
    elif result.get("lower_bound_timesteps") is not None:
        bound, gap = result["lower_bound_timesteps"], 100 * result["gap"]
        line += f", lower bound {bound:.1f} (gap {gap:.2f}%)"
    if optimum:
        line += f", optimum {optimum:.0f} ({result['gap_percent']:+.2f}%)"
    if len(result["batches"]) > 1:
        costs = " + ".join(f"{b['cost_timesteps']:.0f}" for b in result["batches"])
        line += f"\nin {len(result['batches'])} batches (a refill between): {costs}"
    failed = result.get("cost_failures") or []
    if failed:
        line += f"\n{len(failed)} segment(s) failed in the cost lab; see the warnings above"
    return line + "\n"

"""Inverse kinematics per arm and solver: how often it reaches random poses, and how fast.

For each registered arm (`--robots`), `--poses` random tool poses are drawn by forward
kinematics of random joint angles within the limits, kept where the tool point lies in the
arm's workspace (its reach ring, 2 cm to 60 cm above the table). Each solver starts from the
arm's home posture (a far target, the hard case) and counts a success where its solution puts
the tool within 1 mm and 1 degree of the pose:

- `pybullet`: PyBullet's damped least squares (100 iterations, damping 0.01), alone;
- `trac_ik`: TRAC-IK (`pytracik`, in the dev extra; a 5 ms budget, so its answers can vary
  from run to run), alone;
- `solver`: what the cell uses (`IKSolver.solve`): damped least squares, started again from
  fixed seeds where it misses (deterministic).

    python benchmarks/ik.py --json
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np

from assemblyrl.sim.kinematics import IKSolver, quaternion_angle
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.robots.base import LoadedArm

POSITION, ANGLE = 1e-3, math.radians(1.0)
TRAC_IK_TIMEOUT = 0.005  # s


class TracIK:
    """TRAC-IK on the arm's URDF chain, from its base to its tool link (world frame in/out)."""

    def __init__(self, ik: IKSolver) -> None:
        import pytracik

        from assemblyrl.sim.quiet import c_output_silenced

        urdf, base, tip = ik.chain()
        self._ik = pytracik.ik
        with c_output_silenced():  # KDL warns about the root link's inertia
            self._solver = pytracik.TRAC_IK(
                base, tip, Path(urdf).read_text(), TRAC_IK_TIMEOUT, 1e-6, pytracik.SolveType.Speed
            )
        # the limits PyBullet read (KDL misses some URDFs'); continuous joints: a turn each way
        lower = np.clip(np.where(np.isfinite(ik.lower), ik.lower, -math.pi), -math.pi, math.pi)
        upper = np.clip(np.where(np.isfinite(ik.upper), ik.upper, math.pi), -math.pi, math.pi)
        pytracik.set_joint_limits(self._solver, lower, upper)
        self._base = np.asarray(ik.model.base_position, dtype=float)

    def solve(self, position, orientation, seed):
        x, y, z = np.asarray(position, dtype=float) - self._base
        qx, qy, qz, qw = orientation
        out = self._ik(self._solver, np.asarray(seed, dtype=float), x, y, z, qx, qy, qz, qw)
        return None if out[0] < 0 else np.asarray(out[1:], dtype=float)


def random_poses(ik: IKSolver, count: int, rng: np.random.Generator) -> list[tuple]:
    """Reachable tool poses (position, quaternion) in the arm's workspace."""
    reach = ik.model.reach
    lower = np.where(np.isfinite(ik.lower), ik.lower, -math.pi)
    upper = np.where(np.isfinite(ik.upper), ik.upper, math.pi)
    poses = []
    while len(poses) < count:
        position, quat = ik.forward(rng.uniform(lower, upper))
        radius = math.hypot(position[0] - reach.base[0], position[1] - reach.base[1])
        inside = reach.min_radius <= radius <= reach.max_radius
        if inside and 0.02 <= position[2] <= reach.max_height:
            poses.append((position, quat))
    return poses


def measure(ik: IKSolver, poses: list[tuple], solve) -> dict:
    """Success within 1 mm / 1 degree and solve times of one solver over the poses."""
    home = np.asarray(ik.model.home, dtype=float)
    hits, seconds = 0, []
    for position, quat in poses:
        start = time.perf_counter()
        q = solve(position, quat, home)
        seconds.append(time.perf_counter() - start)
        if q is None:
            continue
        reached, got = ik.forward(q)
        close = np.linalg.norm(reached - position) <= POSITION
        hits += bool(close and quaternion_angle(got, quat) <= ANGLE)
    return {
        "success": hits,
        "poses": len(poses),
        "success_rate": round(hits / len(poses), 4),
        "median_ms": round(1000 * statistics.median(seconds), 4),
    }


def solvers(ik: IKSolver) -> dict:
    trac = TracIK(ik)
    return {
        "pybullet": lambda position, quat, seed: ik._ik(position, quat, seed),
        "trac_ik": trac.solve,
        "solver": lambda position, quat, seed: ik.solve(position, quat, seed)[0],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--robots", default=",".join(ARMS), help="comma-separated arms")
    parser.add_argument("--poses", type=int, default=300, help="random poses per arm")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    results = {}
    for robot in args.robots.split(","):
        ik = IKSolver(LoadedArm(ARMS[robot].model(), -1))
        try:
            poses = random_poses(ik, args.poses, np.random.default_rng(args.seed))
            results[robot] = {name: measure(ik, poses, f) for name, f in solvers(ik).items()}
            results[robot]["solver"]["fallbacks"] = ik.fallbacks
        finally:
            ik.close()
    report = {"benchmark": "ik", "poses": args.poses, "seed": args.seed, "results": results}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for robot, rows in results.items():
            for name, row in rows.items():
                print(f"{robot:8s} {name:9s} {row['success']}/{row['poses']} {row['median_ms']} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

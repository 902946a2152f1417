"""How much the framework adds to the physics it steps.

Runs one tower episode and times it (wall clock, cell construction included), logging every
motor command. Then, in the same scene (same seed, the cell as the episode starts) and the same
process, it replays those commands with a bare loop of `stepSimulation` — the same physics
steps, with nothing of the framework around them — and times that. `overhead_ratio` = episode
seconds / bare replay seconds. For reference it also times bare stepping of the idle scene
(`idle_step_wall_s`), which is cheaper than stepping an arm that moves and grasps.

    python benchmarks/sim_overhead.py --json
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from assemblyrl.episode import Hooks, run_episode
from assemblyrl.pipeline import RunConfig
from assemblyrl.structures import resolve_structure


def replay_seconds(cell, log: list, physics_steps: int) -> tuple[float, float]:
    """Bare replay of a command log in `cell`; returns (seconds, idle-stepping seconds).

    The log's entries are (physics step, body, joints, `setJointMotorControlArray` keyword
    arguments); before each physics step k, the commands logged at k are sent again.
    """
    client, first = cell.client, cell.clock.physics_steps
    by_step: dict[int, list] = {}
    for k, *command in log:
        by_step.setdefault(k - first, []).append(command)
    state = client.saveState()
    start = time.perf_counter()
    for _ in range(physics_steps):
        client.stepSimulation()
    idle = time.perf_counter() - start
    client.restoreState(state)
    control = client.POSITION_CONTROL
    start = time.perf_counter()
    for k in range(physics_steps):
        for body, joints, kwargs in by_step.get(k, ()):
            client.setJointMotorControlArray(body, joints, control, **kwargs)
        client.stepSimulation()
    replay = time.perf_counter() - start
    return replay, idle


def final_positions(cell) -> np.ndarray:
    return np.array([cell.block_state(b)[0].position for b in sorted(cell.blocks)])


def measure(structure: str, seed: int, repeats: int) -> dict:
    config = RunConfig(resolve_structure(structure))
    rows = []
    for _ in range(repeats):
        seen: dict = {}

        def keep_log(cell, seen=seen):
            cell.clock.command_log = seen.setdefault("log", [])
            seen["cell"], seen["first"] = cell, cell.clock.physics_steps

        start = time.perf_counter()
        record = run_episode(config, seed, Hooks(on_cell=keep_log))
        episode = time.perf_counter() - start
        steps = record.timesteps + record.settle_timesteps
        physics_steps = seen["cell"].clock.physics_steps - seen["first"]
        timed: dict = {}

        def replay(cell, timed=timed, log=seen["log"], physics_steps=physics_steps):
            timed["replay"], timed["idle"] = replay_seconds(cell, log, physics_steps)

        run_episode(config, seed, Hooks(on_cell=replay))
        rows.append((episode, timed["replay"], timed["idle"]))
    episode, bare, idle = (statistics.median(column) for column in zip(*rows, strict=True))
    return {
        "benchmark": "sim_overhead",
        "structure": structure,
        "seed": seed,
        "repeats": repeats,
        "success": record.success,
        "timesteps": steps,
        "physics_steps": physics_steps,
        "episode_wall_s": round(episode, 4),
        "bare_step_wall_s": round(bare, 4),
        "overhead_ratio": round(episode / bare, 4),
        "idle_step_wall_s": round(idle, 4),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--structure", default="tower")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = measure(args.structure, args.seed, args.repeats)
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

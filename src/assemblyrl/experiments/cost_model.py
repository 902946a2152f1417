"""Fit the learned manipulation-cost model: segments measured in the cost lab across many
scenes, a linear model per segment kind (`planning.learned`), its error on held-out segments
and on held-out episodes executed in full simulation.

    python -m assemblyrl.experiments.cost_model [--robot panda] [--seeds 6] [--jobs 2]
    python -m assemblyrl.experiments.cost_model --test 3000 [--out FILE]

The first writes `planning/models/cost_<robot>.json` (the model the package ships) and prints
the held-out errors, which the model file keeps too. The measured samples are cached (keyed by
the cost lab's version, the skills and the motion), so fitting again is instant. The second
tests the shipped model once on fresh seeds (`--test S`: seeds S to S+4 of the held-out
structures, built in full simulation from truth and from vision) and writes what it found.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from assemblyrl import provenance
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.episode import arm_base, home_tool_pose, layout_blocks, run_episode
from assemblyrl.errors import ConfigError
from assemblyrl.executor import Carrier, travel_heights
from assemblyrl.experiments.runs import RunRequest, build_config
from assemblyrl.outputs import atomic_write_json, cache_dir, check_output_file
from assemblyrl.pipeline import RunConfig, build_problem
from assemblyrl.planning.costs import MeasuredCost
from assemblyrl.planning.learned import (
    KINDS,
    fit_model,
    model_path,
    segment_geometry,
    shipped_model,
)
from assemblyrl.planning.problem import HOME
from assemblyrl.sim.clock import MotionConfig
from assemblyrl.sim.lab import MoveLab, model_key
from assemblyrl.sim.world import Cell
from assemblyrl.skills import SkillParams
from assemblyrl.structures import resolve_structure
from assemblyrl.viewpoints import look_views

#: the scenes the model is fitted on (built-ins that fit the pick area), seeds 0, 1, ...
#: (the single-course walls reach further out along the wall than any held-out slot, so
#: `wall:2x5` is interpolated, not extrapolated: without them it was predicted 2 % short)
TRAIN = ("tower", "wall", "tower:2", "tower:4", "wall:2x3", "wall:2x4", "pyramid:3",
         "wall:1x6", "wall:1x7")  # fmt: skip
#: held out: other seeds of those, and a structure never fitted on
HELD_OUT = ("tower", "wall", "wall:2x5", "pyramid:3")
#: how many seeds of each held-out structure a test (and the held-out set) builds
HELD_OUT_LAYOUTS = 5
HELD_OUT_SEED = 1000
#: the layout of a cached sample file; bump it when its fields change (what the samples
#: measure is keyed by the package's behaviour version, derived: `assemblyrl.provenance`)
SAMPLES_VERSION = 2


def measure_scene(job: tuple[str, str, int]) -> dict[str, list]:
    """Every segment of one scene, measured in the lab, with its geometry."""
    robot, name, seed = job
    structure = resolve_structure(name)
    config = RunConfig(structure, robot=robot)
    blocks = layout_blocks(structure, config.layout, np.random.default_rng(seed))
    travel_z = travel_heights(structure, config.layout, config.skills)
    lab = MoveLab(robot, config.layout, structure.slots, blocks, travel_z, config.skills)
    home = lab.backend.tool_pose()
    measured = MeasuredCost(lambda: lab, lab.grasp)
    by_id = {b.id: b for b in blocks}
    found: dict[str, dict[str, tuple]] = {kind: {} for kind in KINDS}
    problem = build_problem(structure, blocks, measured)
    for location in (HOME, *problem.slots):
        for block, slot in sorted(problem.compatible):
            if slot == location:
                continue
            measured(location, block, slot)
            g = lab.grasp(block, slot)
            keys = {"reach": f"{location}|{block}|{g}", "pick": f"{block}|{g}"}
            keys |= {"carry": f"{block}|{slot}", "place": slot}
            raw = _geometry(lab.carrier, by_id, home, location, block, slot)
            for kind in KINDS:
                if keys[kind] in measured.tables[kind]:  # a failed segment is no sample
                    found[kind][keys[kind]] = (raw[kind], measured.tables[kind][keys[kind]])
    view = look_views(config.layout, lab.backend)[0]
    lab.close()
    # a vision run plans at the observation pose: the first reaches from there, at rest
    from_view = MoveLab(
        robot, config.layout, structure.slots, blocks, travel_z, config.skills, start=view
    )
    first = MeasuredCost(lambda: from_view, from_view.grasp)
    for block, slot in sorted(problem.compatible):
        first(HOME, block, slot)
        key = f"{HOME}|{block}|{from_view.grasp(block, slot)}"
        if key in first.tables["reach"]:
            raw = segment_geometry(from_view.carrier, by_id[block], slot, view, True)
            found["reach"]["view|" + key] = (raw["reach"], first.tables["reach"][key])
    from_view.close()
    return {kind: list(found[kind].values()) for kind in KINDS}


def _geometry(carrier, by_id, home, location, block, slot) -> dict[str, tuple]:
    """The geometry of one pick-and-place's segments, the arm leaving `location`."""
    start = home if location == HOME else carrier.retreat(location)
    return segment_geometry(carrier, by_id[block], slot, start, location == HOME)


def held_out_episode(job: tuple[str, str, int, str]) -> dict:
    """A held-out layout built open-loop by the fixed order, from truth (the arm planning at
    home) or from vision (at the observation pose, after its look): the executed timesteps
    of the carries, and the geometry of each (to predict them with)."""
    robot, name, seed, state = job
    request = RunRequest(structure=name, robot=robot, state=state, planner="fixed")
    config = replace(build_config(request), inspect=False)
    structure = config.structure
    record = run_episode(config, seed)
    blocks = layout_blocks(structure, config.layout, np.random.default_rng(seed))
    carrier = Carrier.of(structure, config.layout, config.skills, arm_base(robot))
    by_id, home = {b.id: b for b in blocks}, home_tool_pose(robot)
    looks = [s.timesteps for s in record.steps if s.kind == "look"]
    if state == "vision":
        with Cell(robot) as cell:
            home = look_views(config.layout, SimManipulator(cell))[0]
    steps, location = [], HOME
    in_slot = {check.slot: check.block for check in record.blocks}  # the simulator's ids
    for _, slot in record.order:
        steps.append(_geometry(carrier, by_id, home, location, in_slot[slot], slot))
        location = slot
    return {
        "structure": name,
        "seed": seed,
        "state": state,
        "success": record.success,
        "executed": record.timesteps - sum(looks),  # no cost model predicts the look
        "steps": steps,
    }


def _pooled(results: list[dict[str, list]]) -> dict[str, list]:
    return {kind: [s for r in results for s in r[kind]] for kind in KINDS}


def segment_errors(model, samples: dict[str, list]) -> dict[str, float]:
    """Mean and worst absolute error (timesteps) per segment kind."""
    out = {}
    for kind in KINDS:
        errors = [abs(model.predict(kind, raw) - t) for raw, t in samples[kind]]
        out[f"{kind}_mean_abs"] = round(statistics.fmean(errors), 3)
        out[f"{kind}_max_abs"] = round(max(errors), 3)
    return out


def episode_errors(model, episodes: list[dict]) -> list[dict]:
    """Each held-out episode's predicted total against the executed one."""
    rows = []
    for e in episodes:
        if not e["success"]:
            continue  # a failed episode's time says nothing about the model
        predicted = sum(model.predict(kind, step[kind]) for step in e["steps"] for kind in KINDS)
        error = 100 * abs(predicted - e["executed"]) / e["executed"]
        row = {"structure": e["structure"], "seed": e["seed"], "state": e["state"]}
        row |= {"executed": e["executed"]}
        rows.append(row | {"predicted": round(predicted, 2), "error_percent": round(error, 3)})
    return rows


def collect(robot: str, seeds: int, jobs: int) -> dict:
    """The samples to fit and test on (measured once, cached by what they were measured
    with)."""
    key = model_key(robot, SkillParams(), MotionConfig())
    version = provenance.behaviour_version()  # samples measured by other code are stale
    what = json.dumps([SAMPLES_VERSION, version, key, TRAIN, HELD_OUT, HELD_OUT_SEED])
    digest = hashlib.sha256(what.encode()).hexdigest()[:12]
    path = cache_dir() / f"cost-samples-{robot}-{seeds}-{digest}.json"
    if path.exists():
        return json.loads(path.read_text())
    train = [(robot, s, seed) for s in TRAIN for seed in range(seeds)]
    held = [(robot, s, HELD_OUT_SEED + k) for s in HELD_OUT for k in range(HELD_OUT_LAYOUTS)]
    runs = [(*job, state) for job in held for state in ("truth", "vision")]
    with ProcessPoolExecutor(jobs) as pool:
        data = {
            "key": key,
            "train_scenes": len(train),
            "train": _pooled(list(pool.map(measure_scene, train))),
            "held_out": _pooled(list(pool.map(measure_scene, held))),
            "episodes": list(pool.map(held_out_episode, runs)),
        }
    atomic_write_json(path, data)
    return data


def _summary(rows: list[dict]) -> dict[str, float | int | None]:
    """Mean and worst error of `rows` (None where none was built)."""
    errors = [r["error_percent"] for r in rows]
    if not errors:
        return {"built": 0, "mean": None, "max": None}
    return {
        "built": len(errors),
        "mean": round(statistics.fmean(errors), 3),
        "max": round(max(errors), 3),
    }


def _check_fresh(first_seed: int, train_seeds: int) -> None:
    """Refuse test seeds the model was fitted on or whose held-out errors chose it."""
    seeds = set(range(first_seed, first_seed + HELD_OUT_LAYOUTS))
    used = set(range(train_seeds)) | set(range(HELD_OUT_SEED, HELD_OUT_SEED + HELD_OUT_LAYOUTS))
    if seeds & used:
        raise ConfigError(
            f"--test {first_seed} takes seeds {min(seeds)}-{max(seeds)}, which the fit used "
            f"(training 0-{train_seeds - 1}, held out {HELD_OUT_SEED}-"
            f"{HELD_OUT_SEED + HELD_OUT_LAYOUTS - 1}); choose fresh ones, e.g. --test 3000"
        )


def test_fresh(robot: str, first_seed: int, jobs: int) -> dict:
    """The shipped model, once, on layouts it was never fitted or tuned on: every held-out
    structure at seeds `first_seed` .. `first_seed + 4`, from truth and from vision."""
    model = shipped_model(robot, model_key(robot, SkillParams(), MotionConfig()))
    seeds = range(first_seed, first_seed + HELD_OUT_LAYOUTS)
    runs = [(robot, s, seed, state) for s in HELD_OUT for seed in seeds
            for state in ("truth", "vision")]  # fmt: skip
    with ProcessPoolExecutor(jobs) as pool:
        episodes = list(pool.map(held_out_episode, runs))
    rows = episode_errors(model, episodes)
    if not rows:
        raise SystemExit("error: no test episode was built; nothing to say of the model")
    summary = {"seeds": f"{seeds[0]}-{seeds[-1]}", "episodes": len(runs), "built": len(rows)}
    for state in ("truth", "vision"):
        summary[state] = _summary([r for r in rows if r["state"] == state])
    for name in HELD_OUT:
        mine = [r for r in rows if r["structure"] == name]
        percent = [100 * (r["predicted"] - r["executed"]) / r["executed"] for r in mine]
        signed = round(statistics.fmean(percent), 3) if percent else None
        summary[name] = _summary(mine) | {"signed_mean": signed}
    summary["all"] = _summary(rows)
    return {"summary": summary, "rows": rows}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--seeds", type=int, default=6, help="training layouts per structure")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--test",
        type=int,
        metavar="SEED",
        help="test the shipped model on seeds SEED..SEED+4 instead of fitting",
    )
    parser.add_argument("--out", type=Path, default=Path("docs/planning/cost_model_test.json"),
                        help="where --test writes what it found")  # fmt: skip
    args = parser.parse_args(argv)
    if args.test is not None:
        try:
            check_output_file(args.out, "--out", ".json")  # before the simulation, not after
            _check_fresh(args.test, args.seeds)
        except ConfigError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        result = test_fresh(args.robot, args.test, args.jobs)
        atomic_write_json(args.out, result)
        print(json.dumps(result["summary"], indent=1))
        return 0
    data = collect(args.robot, args.seeds, args.jobs)
    model = fit_model(args.robot, data["key"], arm_base(args.robot), data["train"])
    episodes = episode_errors(model, data["episodes"])
    errors = [e["error_percent"] for e in episodes]
    held = data["held_out"]
    fit = {
        "train_scenes": data["train_scenes"],
        "train_segments": sum(len(v) for v in data["train"].values()),
        "held_out_segments": sum(len(v) for v in held.values()),
        **{f"held_out_{k}": v for k, v in segment_errors(model, held).items()},
        "held_out_episodes": len(episodes),
        "held_out_episode_error_percent_mean": round(statistics.fmean(errors), 3),
        "held_out_episode_error_percent_max": round(max(errors), 3),
    }
    for state in ("truth", "vision"):
        mine = [e["error_percent"] for e in episodes if e["state"] == state]
        fit[f"held_out_{state}_episodes"] = len(mine)
        fit[f"held_out_{state}_error_percent_mean"] = round(statistics.fmean(mine), 3)
        fit[f"held_out_{state}_error_percent_max"] = round(max(mine), 3)
    model = replace(model, fit=fit)
    path = model.save(model_path(args.robot))
    print(json.dumps({"model": str(path), "fit": fit, "episodes": episodes}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

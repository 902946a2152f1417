"""Structures larger than the pick area: built in batches, the pick area refilled between."""

import json
import subprocess
import sys

import numpy as np
import pytest

from assemblyrl.episode import CellFeeder, layout_blocks, run_episode
from assemblyrl.pipeline import RunConfig
from assemblyrl.sim.world import Cell
from assemblyrl.structures import resolve_structure

pytestmark = pytest.mark.sim


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "assemblyrl.cli", *args], capture_output=True, text=True
    )


def test_a_wall_of_14_blocks_is_built_in_two_batches():
    structure = resolve_structure("wall:3x5")
    record = run_episode(RunConfig(structure), 0)
    assert record.failure is None and record.success and record.batches == 2
    assert {b.slot for b in record.blocks} == set(structure.ids)
    assert all(b.ok and b.standing for b in record.blocks)
    # every loose block was carried once, the second batch's after all of the first
    assert sorted(b for b, _ in record.order) == sorted(f"B{i}" for i in range(1, 15))
    assert max(int(b[1:]) for b, _ in record.order[:7]) == 7


def test_a_refill_lays_its_blocks_in_the_pick_area_clear_of_the_blocks_there():
    structure = resolve_structure("wall:3x5")
    with Cell("panda") as cell:
        order = structure.bottom_up_order()
        rng = np.random.default_rng(3)
        for block in layout_blocks(structure, cell.layout, rng, order[:1]):  # one left lying
            cell.add_block(block.id, block.spec, block.pose)
        assert CellFeeder(cell, structure, 3).refill(order[7:]) is None
        assert sorted(cell.blocks) == sorted(f"B{i}" for i in (1, *range(8, 15)))
        (cx, cy), (sx, sy) = cell.layout.pick_center, cell.layout.pick_size
        centres = np.array([cell.block_state(b)[0].position[:2] for b in cell.blocks])
        assert np.all(np.abs(centres - [cx, cy]) <= [sx / 2, sy / 2])
        gaps = [np.linalg.norm(a - b) for i, a in enumerate(centres) for b in centres[i + 1 :]]
        assert min(gaps) > 0.025 + 0.025  # two half widths and the fingers' clearance
        # a refill with no room says why
        failure = CellFeeder(cell, structure, 3).refill(order[1:7])
        assert failure is not None and "with the 8 block(s) already there" in failure


def test_plan_plans_each_batch_and_adds_them_up():
    result = cli("plan", "--structure", "wall:3x5", "--planner", "certified", "--cost", "learned",
                 "--json")  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    batches = report["batches"]
    assert [len(b["slots"]) for b in batches] == [7, 7]
    assert all(b["proven_optimal"] for b in batches) and report["proven_optimal"]
    # the total is the sum of the printed parts, exactly (not re-rounded from unrounded ones)
    assert report["cost_timesteps"] == round(sum(b["cost_timesteps"] for b in batches), 3)
    assert report["lower_bound_timesteps"] == round(
        sum(b["lower_bound_timesteps"] for b in batches), 3
    )
    assert report["optimal_cost_timesteps"] == pytest.approx(report["cost_timesteps"])
    assert [step for b in batches for step in b["order"]] == report["order"]
    first = {s for _, s in batches[0]["order"]}
    assert first == set(batches[0]["slots"])


def test_compare_and_train_refuse_a_structure_fed_in_batches():
    for command in ("compare", "train"):
        result = cli(command, "--structure", "wall:3x5")
        assert result.returncode == 2
        assert "come in 2 batches: `assemblyrl plan` and `assemblyrl run`" in result.stderr


def test_a_larger_pick_area_holds_a_tower_of_12_at_once(tmp_path):
    result = cli("plan", "--structure", "tower:6", "--planner", "greedy", "--cost", "learned",
                 "--pick-area=-0.18,-0.18,0.38,0.44", "--json")  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert len(json.loads(result.stdout)["batches"]) == 1
    refused = cli("run", "--structure", "wall", "--pick-area", "0,0,0.3,0.3",
                  "--out", str(tmp_path / "out"))  # fmt: skip
    assert refused.returncode == 2 and "out of reach" in refused.stderr
    assert not (tmp_path / "out").exists()

"""The cost lab in PyBullet: a segment that fails is reported, never cached as a cost."""

from __future__ import annotations

import json

import numpy as np
import pytest

import assemblyrl.sim.lab as lab
from assemblyrl.backends.base import Executed
from assemblyrl.episode import layout_blocks
from assemblyrl.errors import AssemblyWarning
from assemblyrl.pipeline import RunConfig, travel_heights
from assemblyrl.planning.costs import FAILURE_PENALTY, MeasuredCost
from assemblyrl.planning.problem import HOME
from assemblyrl.structures import resolve_structure

pytestmark = pytest.mark.sim


def test_a_failed_grasp_is_penalised_reported_and_not_written_to_the_cache(tmp_path, monkeypatch):
    structure = resolve_structure("tower:1")
    config = RunConfig(structure)
    blocks = layout_blocks(structure, config.layout, np.random.default_rng(0))
    real = lab.run_waypoints

    def grasp_fails(backend, waypoints, following=None):
        done = real(backend, waypoints, following)
        if any(w.label.startswith("grasp block") for w in waypoints):
            return Executed(done.timesteps, "grasp block B1: the fingers closed on nothing")
        return done

    monkeypatch.setattr(lab, "run_waypoints", grasp_fails)

    def make_lab():
        travel_z = travel_heights(structure, config.layout, config.skills)
        return lab.MoveLab("panda", config.layout, structure.slots, blocks, travel_z)

    path = tmp_path / "costs.json"
    model = MeasuredCost(make_lab, path=path)
    slot = structure.ids[0]
    with pytest.warns(AssemblyWarning) as records:
        cost = model(HOME, "B1", slot)
    model.close()
    failed = {f.segment: f.reason for f in model.failures}
    # pick fails; carry and place start where a pick ends, so they cannot be measured either
    assert set(failed) == {"pick", "carry", "place"}
    assert failed["pick"] == "grasp block B1: the fingers closed on nothing"
    assert failed["carry"].startswith("the move before it failed: grasp block B1")
    assert len(records) == 3 and all("\n" not in str(r.message) for r in records)
    assert cost > 3 * FAILURE_PENALTY
    saved = json.loads(path.read_text())["segments"]
    assert list(saved["reach"].values()) and all(0 < v < 200 for v in saved["reach"].values())
    assert saved["pick"] == saved["carry"] == saved["place"] == {}


def test_first_moves_are_measured_from_where_the_arm_plans(tmp_path, monkeypatch):
    """A vision run plans at the observation pose, not at home: the lab starts there too."""
    from assemblyrl.episode import scene_costs
    from assemblyrl.types import Pose

    monkeypatch.setenv("ASSEMBLYRL_CACHE", str(tmp_path))
    structure = resolve_structure("tower:1")
    config = RunConfig(structure)
    blocks = layout_blocks(structure, config.layout, np.random.default_rng(0))
    block = min(blocks, key=lambda b: b.pose.y)  # the block nearest the pick area's far edge
    over = Pose(block.pose.x, block.pose.y, 0.3, 0.0)  # a view right above it
    first, second = structure.ids
    from_home, from_view = scene_costs(config, blocks), scene_costs(config, blocks, over)
    assert from_home.path != from_view.path  # a cache per start pose
    whole = [model(HOME, block.id, first) for model in (from_home, from_view)]
    reach = [next(iter(model.tables["reach"].values())) for model in (from_home, from_view)]
    assert abs(reach[0] - reach[1]) > 0.5  # the reach from each start, measured
    # the rest starts above the block either way (the fingers may open a physics step apart)
    assert whole[0] - reach[0] == pytest.approx(whole[1] - reach[1], abs=0.2)
    other = next(b for b in blocks if b.id != block.id)
    # after the first placement both arms are in the same state: the same costs
    assert from_home(first, other.id, second) == pytest.approx(from_view(first, other.id, second))
    from_home.close()
    from_view.close()


def test_a_reach_from_a_slot_is_for_a_block_not_the_one_standing_in_it_and_order_is_moot():
    """The lab's state after placing into a slot held the slot's first block, so a reach from
    there for that very block, with another grasp, found it gone: its pick then closed on
    nothing and was charged 1000 timesteps, or not, by which query came first (`run --state
    truth --seed 3` planned another order on a cold cache than on a warm one)."""
    structure = resolve_structure("tower")
    config = RunConfig(structure)
    blocks = layout_blocks(structure, config.layout, np.random.default_rng(3))
    travel_z = travel_heights(structure, config.layout, config.skills)

    def make_lab():
        return lab.MoveLab("panda", config.layout, structure.slots, blocks, travel_z)

    placed_first, fresh = make_lab(), make_lab()
    try:
        first = structure.ids[0]
        # a slot B1 is carried to with another of its grasps than into the first slot
        other = next(
            s
            for s in structure.ids
            if placed_first.grasp("B1", s) != placed_first.grasp("B1", first)
        )
        placed_first.place(first)  # B1, the first block of the slot's size, into the slot
        from_slot = placed_first.reach(first, "B1", other)  # the arm leaves it for B1
        picks = [placed_first.pick("B1", other), fresh.pick("B1", other)]
        assert 5 < from_slot < 100
        assert picks[0] == pytest.approx(picks[1], abs=1e-9)  # whichever query came first
        assert placed_first.carry("B1", other) == pytest.approx(fresh.carry("B1", other))
    finally:
        placed_first.close()
        fresh.close()

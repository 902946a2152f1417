"""`LiveScene`: executes with the configured skills, and reports the moves that fail."""

from __future__ import annotations

import numpy as np
import pytest

import assemblyrl.envs.scene as scene
import assemblyrl.executor as executor
from assemblyrl.backends.base import Executed
from assemblyrl.episode import layout_blocks
from assemblyrl.errors import AssemblyWarning
from assemblyrl.pipeline import RunConfig
from assemblyrl.planning.costs import FAILURE_PENALTY, SegmentFailure
from assemblyrl.planning.problem import HOME
from assemblyrl.skills import SkillParams
from assemblyrl.structures import resolve_structure


@pytest.fixture
def live(monkeypatch):
    """A LiveScene whose moves are not simulated: each fails after 12 timesteps."""
    structure = resolve_structure("tower:1")
    config = RunConfig(structure, skills=SkillParams(travel_speed=0.3))
    blocks = layout_blocks(structure, config.layout, np.random.default_rng(0))
    params = []
    real = executor.pick_place

    def spy(*args):  # the one executor's waypoints, with the skills it was given
        params.append(next(a for a in args if isinstance(a, SkillParams)))
        return real(*args)

    monkeypatch.setattr(executor, "pick_place", spy)
    monkeypatch.setattr(scene, "SimManipulator", lambda cell: None)
    monkeypatch.setattr(
        scene,
        "run_waypoints",
        lambda backend, w, following=None: Executed(12, "grasp: nothing\nheld"),
    )
    return scene.LiveScene(config, blocks), params


def test_a_failed_move_is_penalised_warned_about_and_kept(live):
    live_scene, params = live
    slot = live_scene.config.structure.ids[0]
    with pytest.warns(AssemblyWarning, match="failed in simulation") as records:
        cost = live_scene._execute(HOME, "B1", slot)
    assert cost == 12 + FAILURE_PENALTY
    assert "\n" not in str(records[0].message)
    assert live_scene.failures == (
        SegmentFailure("pick_place", f"{HOME}|B1|{slot}", "grasp: nothing held"),
    )
    assert params == [SkillParams(travel_speed=0.3)]  # the configured skills, not defaults

"""The learned cost model: features from geometry, a fit that recovers a linear truth, a saved
model checked against what it was measured with, and predictions near the cost lab's."""

from __future__ import annotations

import json

import numpy as np
import pytest

from assemblyrl.backends.sim import SimManipulator
from assemblyrl.episode import arm_base, home_tool_pose, layout_blocks, scene_costs
from assemblyrl.executor import Carrier
from assemblyrl.pipeline import RunConfig
from assemblyrl.planning import HOME, PlanningError
from assemblyrl.planning.learned import (
    KINDS,
    CostModel,
    LearnedCost,
    features,
    fit_linear,
    model_path,
    segment_geometry,
    shipped_model,
)
from assemblyrl.sim.lab import model_key
from assemblyrl.sim.world import Cell
from assemblyrl.structures import resolve_structure
from assemblyrl.types import Pose
from assemblyrl.viewpoints import look_views


def scene(name: str = "tower", seed: int = 0):
    structure = resolve_structure(name)
    config = RunConfig(structure)
    blocks = layout_blocks(structure, config.layout, np.random.default_rng(seed))
    carrier = Carrier.of(structure, config.layout, config.skills, arm_base("panda"))
    return config, blocks, carrier


def test_features_follow_the_geometry():
    _, blocks, carrier = scene()
    near = Pose(blocks[0].pose.x, blocks[0].pose.y, 0.3, 0.0)
    far = Pose(0.3, 0.3, 0.5, 2.0)
    slot = next(iter(carrier.slots))
    geometries = [segment_geometry(carrier, blocks[0], slot, start, True) for start in (near, far)]
    close, away = ({k: features(k, raw[k], carrier.base) for k in KINDS} for raw in geometries)
    assert set(close) == set(KINDS)
    assert close["reach"][1] < away["reach"][1]  # the distance travelled
    for kind in ("pick", "carry", "place"):  # only the reach depends on the start
        assert close[kind] == away[kind]


def test_the_fit_recovers_a_linear_truth():
    rng = np.random.default_rng(0)
    truth = {kind: rng.uniform(-3, 3, size=5) for kind in KINDS}
    samples = {}
    for kind in KINDS:
        features = [[1.0, *rng.uniform(0, 1, size=4)] for _ in range(200)]
        samples[kind] = [(f, float(np.dot(truth[kind], f))) for f in features]
    for kind in KINDS:
        assert np.allclose(fit_linear(samples[kind]), truth[kind], atol=1e-3)


def test_a_saved_model_loads_and_a_bad_one_is_named(tmp_path):
    shipped = CostModel.load(model_path("panda"))
    path = shipped.save(tmp_path / "m.json")
    again = CostModel.load(path)
    assert again.key == shipped.key and again.coefficients == shipped.coefficients
    raw = [-0.2, -0.2, 0.3, 0.0, 1.0, -0.25, -0.15, 0.04, 0.5]
    assert again.predict("reach", raw) == pytest.approx(shipped.predict("reach", raw), abs=0.01)
    path.write_text(json.dumps({"version": 99}))
    with pytest.raises(PlanningError, match=r"m\.json: not a learned cost model"):
        CostModel.load(path)


def test_a_model_for_other_features_is_refused(tmp_path):
    data = json.loads(model_path("panda").read_text())
    data["coefficients"]["carry"] = data["coefficients"]["carry"][:-1]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    with pytest.raises(PlanningError, match="carry has"):
        CostModel.load(path)


def test_one_setting_written_two_ways_is_one_key():
    from assemblyrl.sim.clock import MotionConfig
    from assemblyrl.skills import SkillParams

    one = model_key("panda", SkillParams(), MotionConfig(speed_scale=1))
    assert one == model_key("panda", SkillParams(), MotionConfig(speed_scale=1.0))


def test_the_shipped_model_is_refused_for_other_settings():
    from assemblyrl.sim.clock import MotionConfig
    from assemblyrl.skills import SkillParams

    with pytest.raises(PlanningError, match="fitted for other motion or skill settings"):
        shipped_model("panda", model_key("panda", SkillParams(), MotionConfig(speed_scale=0.5)))


@pytest.mark.sim
def test_predictions_are_near_the_cost_lab_on_a_scene_it_never_saw(tmp_path, monkeypatch):
    monkeypatch.setenv("ASSEMBLYRL_CACHE", str(tmp_path))
    assert model_path("panda").exists()
    config, blocks, carrier = scene("tower", seed=4242)
    from assemblyrl.sim.clock import MotionConfig
    from assemblyrl.skills import SkillParams

    model = shipped_model("panda", model_key("panda", SkillParams(), MotionConfig()))
    learned = LearnedCost(model, carrier, blocks, home_tool_pose("panda"))
    measured = scene_costs(config, blocks)
    slots = [s.id for s in config.structure.slots]
    pairs = [(HOME, b.id, slots[0]) for b in blocks] + [(slots[0], b.id, slots[1]) for b in blocks]
    errors = [abs(learned(*p) - measured(*p)) / measured(*p) for p in pairs]
    measured.close()
    assert np.mean(errors) < 0.03 and max(errors) < 0.08, errors
    # from the observation pose, where a vision run plans (the review found the first fits
    # 50 % off there: they had seen reaches from home only)
    with Cell("panda") as cell:
        view = look_views(config.layout, SimManipulator(cell))[0]
    learned = LearnedCost(model, carrier, blocks, view)
    measured = scene_costs(config, blocks, view)
    firsts = [(HOME, b.id, slots[0]) for b in blocks]
    errors = [abs(learned(*p) - measured(*p)) / measured(*p) for p in firsts]
    measured.close()
    assert np.mean(errors) < 0.03 and max(errors) < 0.08, errors
    assert model.fit["held_out_episode_error_percent_mean"] <= 2.0  # what the fit reported
    assert model.fit["held_out_episode_error_percent_max"] <= 3.0

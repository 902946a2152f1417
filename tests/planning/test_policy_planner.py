"""The neural sequencing policy: features, planner, policy files."""

import numpy as np
import pytest

pytest.importorskip("torch")

from assemblyrl.errors import ConfigError, PlanningError
from assemblyrl.experiments.policy import MAX_TRAIN_BLOCKS
from assemblyrl.planning import GreedyPlanner, plan_cost
from assemblyrl.planning.pair_features import FEATURES, VALID, PairFeatures
from assemblyrl.planning.policy import (
    SHIPPED_POLICY,
    PolicyPlanner,
    load_policy,
    save_policy,
)
from assemblyrl.planning.registry import PLANNERS, make_planner, planner_settings
from assemblyrl.planning.scene import COST_AWARE
from assemblyrl.planning.synthetic import scene_problem


@pytest.fixture(scope="module")
def large():
    """A structure larger than any training one (23 blocks)."""
    problem = scene_problem("wall:3x8", 7)
    assert len(problem.slots) > MAX_TRAIN_BLOCKS
    return problem


def test_shipped_policy_loads_and_is_small():
    scorer = load_policy()
    assert scorer.config.n_features == len(FEATURES)
    assert SHIPPED_POLICY.stat().st_size < 2 << 20
    assert "policy" in PLANNERS and "policy" in COST_AWARE


def test_plan_on_a_larger_structure_is_complete_and_feasible(large):
    plan = make_planner("policy").plan(large, 0)
    assert sorted(s for _, s in plan.steps) == sorted(large.slots)
    assert len({b for b, _ in plan.steps}) == len(large.slots)
    assert plan_cost(large, plan.steps) == pytest.approx(plan.cost)


def test_same_seed_same_plan_and_sampling_never_loses_to_argmax(large):
    first = PolicyPlanner(samples=8).plan(large, 3)
    again = PolicyPlanner(samples=8).plan(scene_problem("wall:3x8", 7), 3)
    argmax = PolicyPlanner(samples=0).plan(large, 3)
    assert first.steps == again.steps
    assert first.cost <= argmax.cost
    # the argmax rollout does not depend on the seed
    assert PolicyPlanner(samples=0).plan(large, 99).steps == argmax.steps


def test_trained_policy_beats_a_random_choice_on_average():
    # the shipped policy's argmax plan against greedy on layouts it never saw: a policy
    # scoring pairs at random would be far above greedy (tens of percent)
    gaps = []
    for seed in range(3):
        problem = scene_problem("pyramid:5", 500 + seed)
        greedy = GreedyPlanner().plan(problem).cost
        gaps.append(PolicyPlanner(samples=0).plan(problem).cost / greedy - 1)
    assert np.mean(gaps) < 0.02


def test_features_are_finite_and_mark_real_rows(large):
    features = PairFeatures(large)
    state = large.initial_state()
    actions = features.candidates(state)
    rows = features.features(state, actions)
    assert rows.shape == (len(actions), len(FEATURES))
    assert np.isfinite(rows).all()
    assert (rows[:, VALID] == 1).all()
    cheapest = rows[:, FEATURES.index("cost_above_min")].argmin()
    # the cheapest pair is greedy's first step
    assert actions[cheapest] == large.action_index(*GreedyPlanner().plan(large).steps[0])


def test_missing_damaged_and_foreign_files_are_refused(tmp_path):
    with pytest.raises(PlanningError, match="policy file"):
        load_policy(tmp_path / "nosuch.pt")
    damaged = tmp_path / "damaged.pt"
    damaged.write_bytes(SHIPPED_POLICY.read_bytes()[:500])
    with pytest.raises(PlanningError, match="cannot be read"):
        load_policy(damaged)
    import torch

    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(PlanningError, match="not an assemblyrl policy"):
        load_policy(foreign)


def test_saved_policy_round_trips(tmp_path, large):
    path = tmp_path / "copy.pt"
    save_policy(load_policy(), path)
    a = PolicyPlanner(policy=path, samples=0).plan(large)
    b = PolicyPlanner(samples=0).plan(large)
    assert a.steps == b.steps


def test_policy_setting_applies_to_the_policy_planner_only(tmp_path):
    with pytest.raises(ConfigError, match="--policy applies to the policy planner only"):
        planner_settings("greedy", None, SHIPPED_POLICY)
    with pytest.raises(PlanningError, match="policy file"):
        planner_settings("policy", None, tmp_path / "nosuch.pt")
    assert planner_settings("policy", None, SHIPPED_POLICY) == {"policy": SHIPPED_POLICY}
    assert planner_settings("policy", None) == {}


def test_files_for_other_features_or_shapes_are_refused_in_one_line(tmp_path):
    import torch

    payload = torch.load(SHIPPED_POLICY, map_location="cpu", weights_only=True)
    cases = {
        "version": ({**payload, "version": -1}, "made for other features"),
        "features": ({**payload, "features": ["cost"]}, "made for other features"),
        # attention heads that do not divide the width: torch asserts while building it
        "heads": (
            {**payload, "config": {**payload["config"], "hidden": 50, "heads": 4}},
            "damaged weights",
        ),
    }
    for name, (content, message) in cases.items():
        path = tmp_path / f"{name}.pt"
        torch.save(content, path)
        with pytest.raises(PlanningError, match=message):
            load_policy(path)


@pytest.mark.parametrize(("settings", "message"), [
    ({"samples": 2.7}, "whole number"), ({"samples": -1}, "0 to 1000"),
    ({"max_pairs": 0}, "max_pairs"),
])  # fmt: skip
def test_bad_decoding_settings_are_refused(settings, message):
    with pytest.raises(PlanningError, match=message):
        PolicyPlanner(**settings)

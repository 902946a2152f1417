"""The closed loop in the simulated cell: each fault kind, injected once, is noticed and
recovered from; without faults the robot's verdicts match the scorer's."""

from __future__ import annotations

from dataclasses import replace

import pytest

from assemblyrl.episode import run_episode
from assemblyrl.experiments.runs import RunRequest, build_config

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def tower1():
    return build_config(RunRequest(structure="tower:1"))


#: the symptom each fault kind shows here (a miss or a noisy frame at the first look)
SYMPTOM = {
    "drop": "dropped",
    "slip": "misplaced",
    "nudge": "misplaced",
    "miss": "too few blocks",
    "noise": "noisy image",
}


#: a seed where the dropped block lands flat and in reach; in some it lands on its side or
#: against the tower, beyond what the gripper's skills can pick (the benchmark counts them)
DROP_SEED = 1


@pytest.mark.parametrize("kind", sorted(SYMPTOM))
def test_one_fault_of_each_kind_is_detected_and_recovered(tower1, kind):
    config = replace(tower1, faults=(kind,), fault_rate=1.0, max_faults=1)
    record = run_episode(config, seed=DROP_SEED if kind == "drop" else 0)
    assert record.success, record.failure
    (fault,) = record.faults
    assert fault.kind == kind and fault.effective
    assert fault.detected and fault.trigger == SYMPTOM[kind] and fault.recovered
    assert record.recoveries[0].trigger == SYMPTOM[kind]
    assert record.extra_timesteps > 0
    # every placement judged by the robot and the scorer alike
    assert all(i.robot_ok == i.truth_ok for i in record.inspections)


def test_without_faults_each_block_is_looked_at_once_and_judged_as_the_truth(tower1):
    record = run_episode(tower1, seed=1)
    assert record.success and record.recoveries == () and record.extra_timesteps == 0
    assert [(i.slot, i.robot_ok, i.truth_ok) for i in record.inspections] == [
        ("L1-a", True, True),
        ("L1-b", True, True),
    ]
    open_loop = run_episode(replace(tower1, inspect=False), seed=1)
    assert open_loop.success and open_loop.inspections == ()
    assert open_loop.timesteps < record.timesteps  # the looks cost time

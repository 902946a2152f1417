from pathlib import Path

import pytest

from assemblyrl.episode import run_episode
from assemblyrl.pipeline import RunConfig
from assemblyrl.structures import load_structure, resolve_structure
from assemblyrl.tasks import Tolerances

pytestmark = pytest.mark.sim
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def assert_built(record, structure):
    assert record.failure is None
    assert record.success
    assert {b.slot for b in record.blocks} == set(structure.ids)
    for block in record.blocks:
        assert block.ok and block.standing
        assert block.position_error_m < 0.005
        assert block.yaw_error_deg < 3.0


@pytest.mark.parametrize(("name", "seed"), [("tower", 100), ("tower", 101), ("wall", 100)])
def test_builtins_are_built(name, seed):
    structure = resolve_structure(name)
    record = run_episode(RunConfig(structure), seed)
    assert_built(record, structure)


def test_every_timestep_is_counted():
    structure = resolve_structure("tower:1")
    record = run_episode(RunConfig(structure), 3)
    assert record.timesteps == sum(step.timesteps for step in record.steps)
    assert record.timesteps > 35 * len(structure.slots)  # ~50 per block with gripper time
    assert record.assembly_time_s == pytest.approx(record.timesteps / 25)
    # the check waits until the blocks are measured at rest: a few steps, at most a second
    assert 3 <= record.settle_timesteps <= 25


def test_same_seed_same_episode():
    config = RunConfig(resolve_structure("tower:1"))
    a, b = run_episode(config, 7), run_episode(config, 7)
    assert a.timesteps == b.timesteps and a.order == b.order
    assert [x.position_error_m for x in a.blocks] == [x.position_error_m for x in b.blocks]


def test_a_users_file_is_built_in_support_order_with_its_ids():
    structure = load_structure(EXAMPLES / "gate.yaml")
    record = run_episode(RunConfig(structure), 11)
    assert_built(record, structure)
    order = [slot for _, slot in record.order]
    for i, slot in enumerate(order):
        assert structure.predecessors(slot) <= set(order[:i])


def test_success_looks_at_every_block():
    # A 0.01 mm tolerance no real placement meets: the same episode must then fail, block by
    # block, although every action succeeded.
    structure = resolve_structure("tower:1")
    tight = RunConfig(structure, tolerances=Tolerances(position=1e-5))
    record = run_episode(tight, 3)
    assert all(step.failure is None for step in record.steps)
    assert record.failure.startswith("slot L1-")  # the reason names the slot that failed
    assert not record.success
    assert not any(b.ok for b in record.blocks)

"""`greedy_match` and `goal_success`: the scorer's per-block check, vectorised for HER."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from assemblyrl.tasks import (
    GOAL_FIELDS,
    Tolerances,
    block_goal,
    check_block,
    goal_success,
    greedy_match,
    success,
)
from assemblyrl.types import BlockSpec, Pose

JENGA = BlockSpec()
TOL = Tolerances()
SLOTS = [
    Pose(-0.2, 0.125, 0.0075, 0.0),
    Pose(-0.2, 0.175, 0.0075, 0.0),
    Pose(-0.2, 0.15, 0.0225, 1.57),
]


def test_greedy_match_takes_the_closest_pair_first():
    # slot 0 is nearest block 1 (0.1), slot 1 too (0.05): slot 1 takes it, slot 0 gets block 0
    distance = np.array([[0.3, 0.1], [0.6, 0.05]])
    assert greedy_match(distance).tolist() == [0, 1]


def test_greedy_match_leaves_a_slot_without_a_fitting_block():
    distance = np.array([[0.1, np.inf], [0.2, np.inf]])
    assert greedy_match(distance).tolist() == [0, -1]


def test_greedy_match_is_vectorised_over_leading_axes():
    one = np.array([[0.3, 0.1], [0.6, 0.05]])
    other = np.array([[0.1, 0.3], [0.05, 0.6]])
    batch = np.stack([one, other])[None]  # (1, 2, slots, blocks)
    assert greedy_match(batch).tolist() == [[[0, 1], [1, 0]]]


def goals(poses, tilts):
    return np.concatenate([block_goal(p, t, JENGA) for p, t in zip(poses, tilts, strict=True)])


def scalar_success(poses, tilts, fits):
    """The scorer's way, written independently: every (distance, slot, block) pair that fits,
    sorted, taken when both are free; then check_block per slot and `success`."""
    pairs = sorted(
        (math.dist(poses[j].position, s.position), i, j)
        for i, s in enumerate(SLOTS)
        for j in range(len(poses))
        if fits[i][j]
    )
    checks, used_slots, used_blocks = [], set(), set()
    for _, i, j in pairs:
        if i not in used_slots and j not in used_blocks:
            used_slots.add(i)
            used_blocks.add(j)
            checks.append(check_block(str(i), str(j), poses[j], tilts[j], SLOTS[i], JENGA, TOL))
    return success(checks, len(SLOTS))


offsets = st.tuples(
    st.floats(-0.015, 0.015), st.floats(-0.015, 0.015), st.floats(-0.015, 0.015),
    st.floats(-0.4, 0.4), st.floats(0.0, 0.3),
)  # fmt: skip


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    st.lists(offsets, min_size=3, max_size=3),
    st.permutations([0, 1, 2]),
    st.sampled_from([0.0, math.pi]),
    st.one_of(  # blocks of one size (most cases), or some that fit only some slots
        st.just([[True] * 3] * 3),
        st.lists(st.lists(st.booleans(), min_size=3, max_size=3), min_size=3, max_size=3),
    ),
)
def test_goal_success_agrees_with_check_block(offset, order, flip, fits):
    poses, tilts = [], []
    for slot, (dx, dy, dz, dyaw, tilt) in zip(SLOTS, offset, strict=True):
        poses.append(Pose(slot.x + dx, slot.y + dy, slot.z + dz, slot.yaw + dyaw + flip))
        tilts.append(tilt)
    poses, tilts = [poses[i] for i in order], [tilts[i] for i in order]
    symmetry = np.full(3, JENGA.yaw_symmetry)
    desired = goals(SLOTS, [0.0] * 3)
    got = goal_success(goals(poses, tilts), desired, np.array(fits), symmetry, TOL)
    assert bool(got) == scalar_success(poses, tilts, fits)


def test_goal_success_is_vectorised_and_needs_every_slot():
    fits, symmetry = np.ones((3, 3), dtype=bool), np.full(3, JENGA.yaw_symmetry)
    desired = goals(SLOTS, [0.0] * 3)
    placed = goals(SLOTS[::-1], [0.0] * 3)  # blocks are interchangeable: any order succeeds
    one_off = placed.copy()
    one_off[GOAL_FIELDS * 1] += 0.02  # one block 2 cm away
    fallen = placed.copy()
    fallen[GOAL_FIELDS * 2 + 5] = math.cos(math.radians(30))
    batch = np.stack([placed, one_off, fallen])
    assert goal_success(batch, np.stack([desired] * 3), fits, symmetry, TOL).tolist() == [
        True,
        False,
        False,
    ]


def test_a_block_that_does_not_fit_a_slot_cannot_fill_it():
    fits = np.array([[True, True, False]] * 3)  # block 2 has another size
    symmetry = np.full(3, JENGA.yaw_symmetry)
    desired = goals(SLOTS, [0.0] * 3)
    assert not goal_success(goals(SLOTS, [0.0] * 3), desired, fits, symmetry, TOL)

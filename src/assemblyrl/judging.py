"""Judging a placed block: the robot's verdict from what it saw, and failures in words.

The robot's verdict (`judge`) and the scorer's (`assemblyrl.sim.scorer`) apply the same
`tasks.check_block` with the same tolerances, one to an estimate, the other to the truth,
so the two can be compared block by block.
"""

from __future__ import annotations

from collections.abc import Sequence

from assemblyrl.metrics import Verdict
from assemblyrl.perception import Inspection
from assemblyrl.structures.spec import Structure
from assemblyrl.tasks import BlockCheck, Tolerances, check_block
from assemblyrl.types import BlockSpec, Pose

#: a top face whose sides differ from the block's by more than this (m) is not seen whole
FOOTPRINT_TOLERANCE = 0.006
#: a block out of tolerance or not seen whole, with something unknown above this much of its
#: footprint, is hidden: the robot cannot tell where it is until that is taken off
HIDDEN_SHARE = 0.1


def check_failure(
    checks: Sequence[BlockCheck], structure: Structure, tolerances: Tolerances
) -> str | None:
    """Why the blocks fail the check, slot by slot (the first in full), or None if they pass.

    Args:
        checks: the scorer's checks.
        structure: the structure they were checked against (a slot without a check had no
            block of its size left for it).
        tolerances: the tolerances the checks used.
    """
    by_slot = {c.slot: c for c in checks}
    failed = [s for s in structure.ids if s not in by_slot or not by_slot[s].ok]
    if not failed:
        return None
    first = failed[0]
    if first in by_slot:
        reason = slot_failure(by_slot[first], tolerances)
    else:
        reason = f"slot {first}: no block of its size near it"
    if len(failed) > 1:
        more = len(failed) - 1
        reason += f"; {more} more slot{'s' * (more > 1)} failed the check: {', '.join(failed[1:])}"
    return reason


def slot_failure(check: BlockCheck, tolerances: Tolerances) -> str:
    """Why one block fails its slot's check, in words."""
    problems = []
    if check.position_error_m > tolerances.position:
        problems.append(
            f"ended {_mm(check.position_error_m)} from its slot "
            f"(tolerance {_mm(tolerances.position)})"
        )
    if check.yaw_error_deg > tolerances.yaw_deg:
        problems.append(
            f"turned {check.yaw_error_deg:.1f}° from the slot's yaw "
            f"(tolerance {tolerances.yaw_deg:.1f}°)"
        )
    if not check.standing:
        problems.append(
            f"not standing (tilt {check.tilt_deg:.0f}°, tolerance {tolerances.tilt_deg:.1f}°)"
        )
    if not problems:  # a measurement that compares with nothing (nan) still fails
        problems.append(
            f"failed the check ({_mm(check.position_error_m)} from its slot, "
            f"{check.yaw_error_deg:.1f}° yaw error, tilt {check.tilt_deg:.0f}°)"
        )
    return f"slot {check.slot}: block {check.block} " + ", ".join(problems)


def _mm(metres: float) -> str:
    # one decimal, more where that would print a small tolerance or error as 0.0
    return f"{metres * 1000:.{1 if abs(metres) >= 1e-4 else 3}f} mm"


def judge(
    slot: str, block: str, seen: Inspection, target: Pose, spec: BlockSpec, tolerances: Tolerances
) -> Verdict:
    """The robot's verdict on a block it placed, from what its inspection saw."""
    estimate = seen.estimate
    if seen.failure is not None:
        return Verdict(slot, block, False, seen.failure)
    if estimate is None:
        if seen.hidden > HIDDEN_SHARE:
            return _hidden(slot, block, seen.hidden)
        return Verdict(
            slot, block, False, f"slot {slot}: no top face where block {block} should be"
        )
    pose = estimate.pose
    check = check_block(slot, block, pose, estimate.tilt, target, spec, tolerances)
    length, width = sorted(spec.size[:2], reverse=True)
    seen_long, seen_short = estimate.footprint
    whole = (
        abs(seen_long - length) <= FOOTPRINT_TOLERANCE
        and abs(seen_short - width) <= FOOTPRINT_TOLERANCE
    )
    if check.ok and whole:
        return Verdict(slot, block, True, None, pose, estimate.tilt, whole)
    if seen.hidden > HIDDEN_SHARE and check.standing:  # (a tilted block rises above its top)
        return _hidden(slot, block, seen.hidden, pose, estimate.tilt, whole)
    reason = (
        slot_failure(check, tolerances)
        if not check.ok
        else (
            f"slot {slot}: block {block}'s top face is {seen_long * 1000:.0f} x "
            f"{seen_short * 1000:.0f} mm at its height, "
            f"not {length * 1000:.0f} x {width * 1000:.0f}"
        )
    )
    return Verdict(slot, block, False, reason, pose, estimate.tilt, whole)


def _hidden(slot: str, block: str, share: float, pose=None, tilt=None, whole=None) -> Verdict:
    reason = f"slot {slot}: something rests on block {block}, hiding {share:.0%} of its top"
    return Verdict(slot, block, False, reason, pose, tilt, whole, hidden=True)

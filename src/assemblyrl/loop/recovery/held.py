"""Let go of what the fingers still hold: a pick's first opening that cannot bring the fingers
in to the width asked finds something still between them (a block a release did not let go,
wedged across them); one that cannot open them out to it has their tips pinched on what lies
under them (a block that slipped out as it was lowered, the fingers closing onto it)."""

from __future__ import annotations

from assemblyrl.backends.base import Executed
from assemblyrl.loop.context import Context
from assemblyrl.metrics import StepRecord
from assemblyrl.skills import Action, Waypoint

#: an opening that leaves the fingers this much (m) short of the width asked did not open them
PINCHED = 0.002


def let_go_if_held(ctx: Context, opening: Waypoint, done: Executed) -> bool:
    """Whether `done` failed at `opening`, the first opening of a pick, because the fingers
    could not come in to the width asked: they still hold something (a block a release did
    not let go, wedged across them). They open wide and the arm rises, for the next look to
    find where it fell. Or because they could not open out to it: pinched on what lies under
    them, they rise off it and open again."""
    if done.failed_at is not opening or opening.action is not Action.GRIP:
        return False
    arm = ctx.agent.arm
    width = arm.gripper_width()
    if width < opening.width - PINCHED:  # pinched: rise off what they press on, open again
        detail = f"{done.failure}: the fingers are pinched on what lies under them"
        ctx.journal.noticed("release blocked", None, None, detail)
        ctx.rise("", "")
        opened = arm.grip(opening.width, f"{opening.label}, risen")
        ctx.journal.record(StepRecord("", "", opened.timesteps, opened.failure, "carry", True))
        return True
    if width <= opening.width:
        return False
    detail = f"{done.failure}: something is still between the fingers"
    ctx.journal.noticed("release blocked", None, None, detail)
    opened = arm.grip(ctx.agent.hand.stroke, "open wide: let go of what the fingers hold")
    ctx.journal.record(StepRecord("", "", opened.timesteps, opened.failure, "carry", True))
    ctx.rise("", "")
    return True

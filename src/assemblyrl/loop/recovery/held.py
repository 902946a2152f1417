"""Let go of what the fingers still hold: a pick's first opening that cannot bring the fingers
in to the width asked finds something still between them (a block a release did not let go,
wedged across them)."""

from __future__ import annotations

from assemblyrl.backends.base import Executed
from assemblyrl.loop.context import Context
from assemblyrl.metrics import StepRecord
from assemblyrl.skills import Action, Waypoint


def let_go_if_held(ctx: Context, opening: Waypoint, done: Executed) -> bool:
    """Whether `done` failed at `opening`, the first opening of a pick, because the fingers
    could not come in to the width asked: they still hold something (a block a release did
    not let go, wedged across them). They open wide and the arm rises, for the next look to
    find where it fell."""
    if done.failed_at is not opening or opening.action is not Action.GRIP:
        return False
    arm = ctx.agent.arm
    width = arm.gripper_width()
    if width <= opening.width:
        return False
    detail = f"{done.failure}: something is still between the fingers"
    ctx.journal.noticed("release blocked", None, None, detail)
    opened = arm.grip(ctx.agent.hand.stroke, "open wide: let go of what the fingers hold")
    ctx.journal.record(StepRecord("", "", opened.timesteps, opened.failure, "carry", True))
    ctx.rise("", "")
    return True

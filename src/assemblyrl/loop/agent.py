"""An agent: an arm the loop hands tasks to, with its own `Manipulator`, eyes, carries, reach
and pick area.

The loop and the stages never call an arm but through its agent, and never assume there is
only one: the world model is shared, the reach, the hand, the views and the pick area are the
agent's. A second arm is a second `Agent` (see docs/design.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from assemblyrl.backends.base import Executed, Manipulator, run_waypoints
from assemblyrl.executor import Carrier
from assemblyrl.loop.tasks import Carry, Handle, Inspect, Look, Task
from assemblyrl.perception import Inspection, Perception, StateSource
from assemblyrl.skills import Action, Waypoint
from assemblyrl.structures.spec import Hand
from assemblyrl.types import ActionResult, Pose
from assemblyrl.viewpoints import look_views, pick_tiles
from assemblyrl.workcell import CellLayout


@dataclass
class Agent:
    """An arm and what is its own.

    Args:
        arm: the arm (simulated or real).
        eyes: where its estimate of the blocks comes from.
        carrier: the waypoints of its pick-and-places into the structure's slots.
        layout: its cell: the pick area it picks from, the build origin.
        name: what reports call it.
    """

    arm: Manipulator
    eyes: StateSource
    carrier: Carrier
    layout: CellLayout
    name: str = "arm"
    #: where the arm started (home): the cost lab measures first moves from elsewhere
    start: Pose = field(init=False)

    def __post_init__(self) -> None:
        self.start = self.arm.tool_pose()
        self._do: dict[type, Callable] = {
            Carry: self._move,
            Handle: self._move,
            Look: self._look,
            Inspect: self._inspect,
        }

    # -- what is its own ---------------------------------------------------------------------

    @property
    def hand(self) -> Hand:
        return self.arm.hand

    @property
    def fingertip_depth(self) -> float:
        return self.arm.fingertip_depth

    def reaches(self, pose: Pose) -> bool:
        return self.arm.reaches(pose)

    def tool_pose(self) -> Pose:
        return self.arm.tool_pose()

    @property
    def clear_z(self) -> float:
        """A tool height that clears everything around: the highest of the carries' travels."""
        return max(self.carrier.pick_z, *self.carrier.travel_z.values())

    def views(self) -> tuple[Pose, ...]:
        """Where it looks from for loose blocks: its pick area's views, then the build's."""
        return look_views(self.layout, self.arm)

    def tiles(self) -> int:
        """How many of `views` are views of the pick area."""
        return len(pick_tiles(self.layout, self.arm))

    # -- doing tasks ---------------------------------------------------------------------

    def do(self, task: Task) -> Executed | Perception | Inspection:
        """Carry out `task` and say what came of it."""
        return self._do[type(task)](task)

    def _move(self, task: Carry | Handle) -> Executed:
        return run_waypoints(self.arm, task.waypoints, getattr(task, "following", None))

    def _look(self, task: Look) -> Perception:
        return self.eyes.look(self.arm, task.view, task.specs, task.known, task.build)

    def _inspect(self, task: Inspect) -> Inspection:
        return self.eyes.inspect(
            self.arm, task.view, task.target, task.spec, task.beside, task.then, task.build
        )

    def rise(self) -> ActionResult | None:
        """Straight up from wherever it is to the height it looks from, so the travel to look
        is free of what is below (None: it is that high already)."""
        here = self.arm.tool_pose()
        height = self.views()[0].z
        if here.z >= height:
            return None
        up = Waypoint(Action.MOVE, "rise to look again", Pose(here.x, here.y, height, here.yaw))
        return self.arm.move(up)

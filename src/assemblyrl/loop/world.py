"""The world model: what the robot believes is where, the one place those beliefs live.

Perception results and the outcomes of actions change it, through methods named after what
happened (`found`, `in_place`, `placed_in`, `knocked`, `set_down`, `descent_blocked`, ...);
every stage reads it, and readers that keep a view take a frozen `Belief`
(`WorldModel.snapshot`). It is shared by every agent: what an arm holds is kept per agent,
nothing else assumes there is one arm.

It imports nothing from the simulator: it is what the robot believes, not what is.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence, Set
from dataclasses import dataclass, field
from types import MappingProxyType

from assemblyrl.clearance import corners, overlap_area
from assemblyrl.metrics import Verdict
from assemblyrl.perception import Clutter, Leaned
from assemblyrl.structures.spec import Structure
from assemblyrl.types import BlockPose, BlockSpec, Pose
from assemblyrl.workcell import CellLayout

#: two sightings this close (m) in plan are one block, ...
SAME_BLOCK = 0.015
#: ... if their centres' heights differ by less than this (m): half a course (a block resting
#: on another is a block height, 15 mm or more, above it)
SAME_LEVEL = 0.0075
#: a patch a frame shows this close (m) in plan to one found to be no placed block's is that one
DISMISSED_NEAR = 0.02
#: a loose block whose footprint overlaps an empty slot's by more than this (m²) lies in it
IN_SLOT_AREA = 1e-5

Obstacle = tuple[Pose, BlockSpec]


def same_place(a: Pose, b: Pose) -> bool:
    """Two sightings of one block (or a sighting of a block where one is believed to be)."""
    return math.dist(a.position[:2], b.position[:2]) < SAME_BLOCK and abs(a.z - b.z) < SAME_LEVEL


@dataclass(frozen=True)
class Sighting:
    """What one search saw: the loose blocks, and what is not (yet) a block to carry: blocks
    on a side, leaning, resting on another (`stacked`, among `blocks`), and things no block's
    face explains."""

    blocks: tuple[BlockPose, ...] = ()
    fallen: tuple[BlockPose, ...] = ()
    leaning: tuple[Leaned, ...] = ()
    stacked: tuple[BlockPose, ...] = ()
    clutter: tuple[Clutter, ...] = ()


class _Reads:
    """What every reader asks of the beliefs, live (`WorldModel`) or frozen (`Belief`)."""

    placed: Mapping[str, BlockPose]
    loose: Mapping[str, BlockPose]
    active: Set[str]
    blocked: Sequence[tuple[float, float]]
    slid: Sequence[tuple[float, float]]

    @property
    def standing(self) -> list[Obstacle]:
        """The placed blocks, as (pose, size): what every move must keep clear of."""
        return [(b.pose, b.spec) for b in self.placed.values()]

    def build(self) -> dict[str, Obstacle]:
        """The build believed: slot id -> (pose, size) of each placed block, where it was
        last seen."""
        return {s: (b.pose, b.spec) for s, b in self.placed.items()}

    def known(self) -> list[Obstacle]:
        """Every block believed somewhere: the placed ones, then the loose ones."""
        return [(b.pose, b.spec) for b in (*self.placed.values(), *self.loose.values())]

    def obstacles(self, block: BlockPose, also: Iterable[Obstacle] = ()) -> list[Obstacle]:
        """The blocks known besides `block`: those placed, the other loose ones and `also`."""
        known = (*self.placed.values(), *self.loose.values())
        return [(b.pose, b.spec) for b in known if b.id != block.id] + list(also)

    def blocked_at(self, block: BlockPose) -> int:
        """How often a pick descent was blocked where `block` lies."""
        here = block.pose.position[:2]
        return sum(math.dist(xy, here) < SAME_BLOCK for xy in self.blocked)

    def slid_from(self, xy: tuple[float, float]) -> int:
        """How often a block was slid from where `xy` is."""
        return sum(math.dist(xy, other) < SAME_BLOCK for other in self.slid)

    def empty(self, structure: Structure) -> list[str]:
        """The active slots with no block believed in them, in the structure's order."""
        return [s for s in structure.ids if s in self.active and s not in self.placed]


@dataclass(frozen=True)
class Belief(_Reads):
    """A frozen snapshot of the world model, for readers that keep a view.

    Attributes:
        placed: slot id -> the block believed in it (where it was last seen).
        verdicts: slot id -> the last verdict on its block.
        loose: block id -> a loose block seen, where it was seen.
        sighting: the awkward things the last search saw.
        covered: slots whose blocks something unknown rests on, hiding them.
        holds: agent name -> the id of the block its fingers hold (None: empty).
        active: the slots whose blocks have been fed to the pick area.
        blocked: where pick descents were blocked, (x, y), once for each time.
        slid: where blocks were slid from, (x, y), once for each time.
        aside: block id -> where a recovery set it down since the last search.
        lost: slot id -> the block placed there that a look found out of it, no search since
            having seen every block the empty slots need.
    """

    placed: Mapping[str, BlockPose]
    verdicts: Mapping[str, Verdict]
    loose: Mapping[str, BlockPose]
    sighting: Sighting
    covered: frozenset[str]
    holds: Mapping[str, str | None]
    active: frozenset[str]
    blocked: tuple[tuple[float, float], ...]
    slid: tuple[tuple[float, float], ...]
    aside: Mapping[str, Pose]
    lost: Mapping[str, BlockPose]


@dataclass
class WorldModel(_Reads):
    """What the robot believes (see the module); `snapshot()` for a frozen view.

    Args:
        structure: what is being built.
        layout: where its slots are.
        agents: the names of the arms working on it.
    """

    structure: Structure
    layout: CellLayout
    agents: Sequence[str] = ("arm",)
    placed: dict[str, BlockPose] = field(default_factory=dict)
    verdicts: dict[str, Verdict] = field(default_factory=dict)
    loose: dict[str, BlockPose] = field(default_factory=dict)
    sighting: Sighting = field(default_factory=Sighting)
    covered: set[str] = field(default_factory=set)
    holds: dict[str, str | None] = field(default_factory=dict)
    active: set[str] = field(default_factory=set)
    blocked: list[tuple[float, float]] = field(default_factory=list)
    slid: list[tuple[float, float]] = field(default_factory=list)
    aside: dict[str, Pose] = field(default_factory=dict)
    #: slot id -> the block placed there that a look found out of it (knocked, or gone from
    #: it as it was let go), until a search sees every block the empty slots need or the slot
    #: is filled again: where a heap no look can make out may hold it
    lost: dict[str, BlockPose] = field(default_factory=dict)
    #: where a frame showed the build otherwise than believed and the slot's view found its
    #: block in place all the same: (x, y, z) of each such patch (something loose beside it)
    dismissed_at: list[tuple[float, float, float]] = field(default_factory=list)
    #: carries made into each slot
    attempts: Counter[str] = field(default_factory=Counter)

    def __post_init__(self) -> None:
        self.holds = {name: None for name in self.agents}

    def snapshot(self) -> Belief:
        """A frozen copy of what is believed now."""
        return Belief(
            MappingProxyType(dict(self.placed)),
            MappingProxyType(dict(self.verdicts)),
            MappingProxyType(dict(self.loose)),
            self.sighting,
            frozenset(self.covered),
            MappingProxyType(dict(self.holds)),
            frozenset(self.active),
            tuple(self.blocked),
            tuple(self.slid),
            MappingProxyType(dict(self.aside)),
            MappingProxyType(dict(self.lost)),
        )

    # -- what perception says ------------------------------------------------------------

    def fed(self, batch: Sequence[str]) -> None:
        """The blocks of the slots of `batch` were laid in the pick area."""
        self.active |= set(batch)

    def found(self, blocks: Iterable[BlockPose]) -> None:
        """A search saw every block the empty slots need: these are the loose ones."""
        self.loose = {b.id: b for b in blocks}
        self.sighting = Sighting()
        self.aside.clear()
        self.lost.clear()

    def sighted(self, sighting: Sighting) -> None:
        """A search saw awkward things (on a side, leaning, stacked, clutter) to deal with."""
        self.sighting = sighting
        self.aside.clear()

    def in_place(self, block: BlockPose, verdict: Verdict) -> None:
        """A look found `block`, placed in `verdict.slot`, in tolerance, where it was seen."""
        self.placed[verdict.slot] = BlockPose(block.id, verdict.pose, block.spec)
        self.verdicts[verdict.slot] = verdict
        self.covered.discard(verdict.slot)
        self.lost.pop(verdict.slot, None)

    def judged(self, verdict: Verdict) -> None:
        """The last verdict on a slot's block, whatever it was."""
        self.verdicts[verdict.slot] = verdict

    def hidden(self, slot_id: str) -> None:
        """Something unknown rests on the block of `slot_id`, hiding it."""
        self.covered.add(slot_id)

    def knocked(self, slot_id: str) -> None:
        """The block of `slot_id` is not where it was placed: it is loose somewhere, for the
        next look to find."""
        self.lost[slot_id] = self.placed.pop(slot_id)
        self.covered.discard(slot_id)

    def went_missing(self, slot_id: str, block: BlockPose) -> None:
        """`block`, just let go in `slot_id`, is not there: it is loose somewhere, for the
        next look to find."""
        self.lost[slot_id] = block

    def picked_where_placed(self, slot_id: str) -> None:
        """The block lost from `slot_id` was picked for where its slot is (found there or
        not): it is looked for there no more."""
        del self.lost[slot_id]

    # -- what actions did ----------------------------------------------------------------

    def taken(self, block_id: str) -> BlockPose:
        """A loose block is about to be carried: it is no longer lying where it was seen."""
        return self.loose.pop(block_id)

    def grasped(self, agent: str, block_id: str | None) -> None:
        """`agent`'s fingers now hold `block_id` (None: they are empty)."""
        self.holds[agent] = block_id

    def placed_in(self, slot_id: str, block: BlockPose) -> None:
        """`block` was let go in `slot_id` and is believed there (as the look that follows
        sees it, where one does)."""
        self.placed[slot_id] = block
        self.lost.pop(slot_id, None)

    def carrying(self, slot_id: str) -> None:
        """A carry into `slot_id` starts."""
        self.attempts[slot_id] += 1

    def not_carried(self, slot_id: str) -> None:
        """The carry counted for `slot_id` was not made (the block was slid clear first)."""
        self.attempts[slot_id] -= 1

    def set_down(self, block_id: str, pose: Pose) -> None:
        """A recovery let `block_id` go at `pose`, aside; the next search sees where it lies."""
        self.aside[block_id] = pose
        self.lost = {s: b for s, b in self.lost.items() if b.id != block_id}

    def dismissed(self, centre: tuple[float, float], z: float) -> None:
        """A patch a frame showed at `centre`, `z` up, is no placed block's: its slot's view
        found the block in place."""
        self.dismissed_at.append((*centre, z))

    def was_dismissed(self, centre: tuple[float, float], z: float) -> bool:
        """Whether a patch there was found to be no placed block's before (`DISMISSED_NEAR`
        in plan, the same level)."""
        return any(
            math.dist(centre, (x, y)) < DISMISSED_NEAR and abs(z - at) < SAME_LEVEL
            for x, y, at in self.dismissed_at
        )

    def descent_blocked(self, xy: tuple[float, float]) -> None:
        """The open fingers came down on something beside the block lying at `xy`."""
        self.blocked.append(xy)

    def slid_away(self, xy: tuple[float, float]) -> None:
        """A block lying at `xy` was slid along from there."""
        self.slid.append(xy)

    # -- readers of the structure's places -------------------------------------------------

    def lies_in(self, block: BlockPose, slot) -> bool:
        """Whether `block`'s footprint overlaps `slot`'s place by more than `IN_SLOT_AREA`."""
        place = corners(self.layout.slot_pose(slot), slot.block)
        return overlap_area(place, corners(block.pose, block.spec)) > IN_SLOT_AREA

    def in_slots(self, block: BlockPose) -> bool:
        """Whether `block`'s footprint overlaps any slot's (on any layer)."""
        return any(self.lies_in(block, slot) for slot in self.structure.slots)

    def in_slot(self, slot_id: str) -> BlockPose | None:
        """A loose block lying partly in an empty slot's place, on its layer (a knocked one,
        or one that fell there): it must go before anything can be placed there."""
        slot = self.structure.slot(slot_id)
        z = self.layout.slot_pose(slot).z
        return next(
            (
                b
                for b in self.loose.values()
                if abs(b.pose.z - z) <= SAME_BLOCK and self.lies_in(b, slot)
            ),
            None,
        )

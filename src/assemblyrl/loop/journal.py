"""What the loop did: every action with its timesteps, the verdicts, what went wrong, and the
`Assembly` that sums it up. The world model holds what the robot believes; this, what it did."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from assemblyrl.metrics import Recovery, StepRecord, Verdict
from assemblyrl.perception import Perception
from assemblyrl.planning.costs import SegmentFailure


@dataclass(frozen=True)
class Observers:
    """Optional callbacks out of the loop (pictures, ghosts, the scorer's own verdicts);
    none changes what the robot does."""

    on_perceived: Callable[[Perception], None] | None = None
    on_placed: Callable[[str], None] | None = None
    on_inspected: Callable[[Verdict], None] | None = None
    on_noticed: Callable[[Recovery], None] | None = None


@dataclass(frozen=True)
class Assembly:
    """What the loop did.

    Attributes:
        order: the carries that placed a block, as (block id, slot id), in order.
        steps: every action (looks, carries, inspections) with its timesteps.
        failure: why the robot gave up, or None if it believes the structure is built.
        predicted: the first plan's cost on the learned model, where one was used (with
            batches, the sum of each batch's first plan).
        cost_failures: moves that failed while that model was measured.
        verdicts: the robot's verdict on each placement.
        recoveries: what went wrong and was recovered from (or given up on).
        timesteps: control timesteps of every action.
        extra_timesteps: those spent because of a recovery (failed carries, looks again,
            carries again, their inspections).
        batches: how many batches of loose blocks were fed (1: all were there at the start).
    """

    order: tuple[tuple[str, str], ...]
    steps: tuple[StepRecord, ...]
    failure: str | None
    predicted: float | None
    cost_failures: tuple[SegmentFailure, ...]
    verdicts: tuple[Verdict, ...]
    recoveries: tuple[Recovery, ...]
    timesteps: int
    extra_timesteps: int
    batches: int = 1


class GiveUp(Exception):
    """The episode cannot go on; the message says why. Raised where the arm is left in a state
    no stage can plan from (a move that cannot be made, a look that cannot be had): it ends the
    run from any depth, and `Loop.run` turns it into the assembly's failure."""


@dataclass
class Journal:
    """The record of one run, appended to as it goes."""

    observers: Observers = field(default_factory=Observers)
    order: list[tuple[str, str]] = field(default_factory=list)
    steps: list[StepRecord] = field(default_factory=list)
    verdicts: list[Verdict] = field(default_factory=list)
    recoveries: list[Recovery] = field(default_factory=list)
    predicted: float | None = None
    cost_failures: tuple[SegmentFailure, ...] = ()
    #: looks taken (a camera's detections are named after the look that saw them)
    looks: int = 0

    @property
    def now(self) -> int:
        """Control timesteps of every action so far."""
        return sum(s.timesteps for s in self.steps)

    def record(self, step: StepRecord) -> None:
        self.steps.append(step)

    def noticed(
        self,
        trigger: str,
        slot: str | None,
        block: str | None,
        detail: str,
        where: Sequence[float] | None = None,
    ) -> None:
        """Something went wrong, of kind `trigger` (`metrics.Recovery`), noticed now; `where`:
        the world point of what was seen, for a claim that something lies there."""
        point = None if where is None else tuple(round(float(v), 4) for v in where)
        recovery = Recovery(trigger, slot, block, " ".join(detail.split()), self.now, where=point)
        self.recoveries.append(recovery)
        if self.observers.on_noticed is not None:
            self.observers.on_noticed(recovery)

    def verdict(self, verdict: Verdict) -> None:
        self.verdicts.append(verdict)
        if self.observers.on_inspected is not None:
            self.observers.on_inspected(verdict)

    def placed(self, block_id: str, slot_id: str) -> None:
        self.order.append((block_id, slot_id))
        if self.observers.on_placed is not None:
            self.observers.on_placed(slot_id)

    def perceived(self, perception: Perception) -> None:
        if self.observers.on_perceived is not None:
            self.observers.on_perceived(perception)

    def last_reason(self, slot_id: str) -> str:
        """The detail of the last thing noticed at `slot_id` (or, where nothing was, that its
        blocks were taken out again for what was noticed about others)."""
        mine = [r.detail for r in self.recoveries if r.slot == slot_id]
        if mine:
            return mine[-1]
        return "nothing about it; its blocks were taken out again for what was seen of others"

    def assembly(self, failure: str | None, batches: int) -> Assembly:
        """What the run did, once it ends (with `failure`, if it gave up)."""
        return Assembly(
            tuple(self.order),
            tuple(self.steps),
            failure,
            self.predicted,
            self.cost_failures,
            tuple(self.verdicts),
            tuple(self.recoveries),
            self.now,
            sum(s.timesteps for s in self.steps if s.recovery),
            batches,
        )

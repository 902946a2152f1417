"""What every stage of the loop works with: the run's config, the shared world model, the
journal of what was done, and the agent whose task it is."""

from __future__ import annotations

from dataclasses import dataclass

from assemblyrl.loop.agent import Agent
from assemblyrl.loop.config import LoopSettings, RunConfig
from assemblyrl.loop.journal import GiveUp, Journal
from assemblyrl.loop.tasks import Task
from assemblyrl.loop.world import WorldModel
from assemblyrl.metrics import StepRecord
from assemblyrl.structures.spec import Structure
from assemblyrl.types import BlockSpec
from assemblyrl.workcell import CellLayout


@dataclass(frozen=True)
class Context:
    """The run's config, world model, journal and the agent at work."""

    config: RunConfig
    world: WorldModel
    journal: Journal
    agent: Agent

    @property
    def settings(self) -> LoopSettings:
        return self.config.loop

    @property
    def structure(self) -> Structure:
        return self.config.structure

    @property
    def layout(self) -> CellLayout:
        return self.agent.layout

    @property
    def specs(self) -> list[BlockSpec]:
        """The size of each slot's block, in slot order."""
        return [s.block for s in self.structure.slots]

    def do(self, task: Task, recovery: bool):
        """Have the agent do `task` and record it (`recovery`: done because of a fault)."""
        done = self.agent.do(task)
        self.record(task, done.timesteps, done.failure, recovery)
        return done

    def record(self, task: Task, timesteps: int, failure: str | None, recovery: bool) -> None:
        self.journal.record(
            StepRecord(task.block_id, task.slot, timesteps, failure, task.kind, recovery)
        )

    def rise(self, slot_id: str, block_id: str) -> None:
        """The agent straight up to the height it looks from (`Agent.rise`), recorded as a
        look's move; a rise that cannot be made ends the run."""
        moved = self.agent.rise()
        if moved is None:
            return
        self.journal.record(
            StepRecord(block_id, slot_id, moved.timesteps, moved.failure, "look", True)
        )
        if not moved.ok:
            raise GiveUp(moved.failure)

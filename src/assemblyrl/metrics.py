"""Episode records and their summaries, as JSON-ready values."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from assemblyrl.tasks import BlockCheck


@dataclass(frozen=True)
class StepRecord:
    """One executed (block, slot) step: its control timesteps and how it ended."""

    block: str
    slot: str
    timesteps: int
    failure: str | None = None


@dataclass(frozen=True)
class EpisodeRecord:
    """Everything measured in one episode.

    Attributes:
        seed: the episode's seed (block layout, and every random choice in it).
        success: every slot holds its block within tolerance, standing.
        timesteps: control timesteps of the assembly (perception, every move, gripper action
            and retreat), not counting the settling period before the check.
        dt: seconds per control timestep.
        order: the executed plan as (block id, slot id).
        steps: per step timesteps and failure.
        blocks: per slot check.
        failure: why the episode failed: the first action failure, else the first slot that
            failed the check (with what was measured); None only for a success.
        settle_timesteps: control timesteps waited before checking.
        predicted_timesteps: the plan's cost on the learned cost model, where one was used.
        cost_failures: moves that failed while the cost model was measured (each charged a
            penalty, not a measured cost), as "segment key: reason".
    """

    seed: int
    success: bool
    timesteps: int
    dt: float
    order: tuple[tuple[str, str], ...]
    steps: tuple[StepRecord, ...]
    blocks: tuple[BlockCheck, ...]
    failure: str | None = None
    settle_timesteps: int = 0
    predicted_timesteps: float | None = None
    cost_failures: tuple[str, ...] = ()

    @property
    def assembly_time_s(self) -> float:
        return self.timesteps * self.dt

    def to_json(self) -> dict:
        return {
            "seed": self.seed,
            "success": self.success,
            "timesteps": self.timesteps,
            "assembly_time_s": round(self.assembly_time_s, 4),
            "order": [list(pair) for pair in self.order],
            "failure": self.failure,
            "settle_timesteps": self.settle_timesteps,
            "predicted_timesteps": self.predicted_timesteps,
            "cost_failures": list(self.cost_failures),
            "steps": [asdict(step) for step in self.steps],
            "blocks": [_block_json(check) for check in self.blocks],
        }


def _block_json(check: BlockCheck) -> dict:
    return {
        "slot": check.slot,
        "block": check.block,
        "position_error_m": round(check.position_error_m, 6),
        "yaw_error_deg": round(check.yaw_error_deg, 4),
        "tilt_deg": round(check.tilt_deg, 4),
        "standing": check.standing,
        "ok": check.ok,
    }


@dataclass(frozen=True)
class Summary:
    """Aggregates over episodes."""

    episodes: int
    success_rate: float
    mean_return: float
    mean_timesteps: float
    mean_assembly_time_s: float
    median_position_error_m: float | None
    median_yaw_error_deg: float | None
    max_position_error_m: float | None
    max_yaw_error_deg: float | None


def summarize(records: Sequence[EpisodeRecord]) -> Summary:
    """Success rate, mean return (minus timesteps), times and per-block error statistics."""
    n = len(records)
    checks = [c for r in records for c in r.blocks]
    positions = [c.position_error_m for c in checks]
    yaws = [c.yaw_error_deg for c in checks]
    mean_steps = statistics.fmean(r.timesteps for r in records) if n else 0.0
    return Summary(
        episodes=n,
        success_rate=sum(r.success for r in records) / n if n else 0.0,
        mean_return=-mean_steps,
        mean_timesteps=mean_steps,
        mean_assembly_time_s=statistics.fmean(r.assembly_time_s for r in records) if n else 0.0,
        median_position_error_m=statistics.median(positions) if positions else None,
        median_yaw_error_deg=statistics.median(yaws) if yaws else None,
        max_position_error_m=max(positions) if positions else None,
        max_yaw_error_deg=max(yaws) if yaws else None,
    )

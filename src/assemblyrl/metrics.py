"""Episode records and their summaries, as JSON-ready values."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from assemblyrl.tasks import BlockCheck
from assemblyrl.types import Pose


@dataclass(frozen=True)
class StepRecord:
    """One action of an episode: its control timesteps and how it ended.

    Attributes:
        block, slot: what it was about ("" for a look at the loose blocks).
        timesteps: control timesteps it took.
        failure: why it failed, or None.
        kind: "carry" (a pick-and-place), "look" (for loose blocks) or "inspect" (a slot).
        recovery: it was done, or wasted, because of a fault (counted in extra timesteps).
    """

    block: str
    slot: str
    timesteps: int
    failure: str | None = None
    kind: str = "carry"
    recovery: bool = False


@dataclass(frozen=True)
class Verdict:
    """The robot's own judgement of a block it placed, from what it saw.

    Attributes:
        slot, block: the slot and the block placed in it.
        ok: within tolerance of the slot, standing, its top face seen whole.
        reason: why not, in words.
        pose, tilt: where the robot saw the block (None if it did not see it).
        whole: its top face was seen at its full size at the slot's height.
        hidden: not judged ok because something unknown rests on it, hiding part of its top
            (a block that fell onto it): it may be in place.
    """

    slot: str
    block: str
    ok: bool
    reason: str | None = None
    pose: Pose | None = None
    tilt: float | None = None
    whole: bool | None = None
    hidden: bool = False


@dataclass(frozen=True)
class Recovery:
    """Something the robot noticed going wrong, and when (its own timestep count).

    Attributes:
        trigger: "empty grasp", "dropped", "misplaced", "missing", "knocked", "covered",
            "fallen", "leaning", "stacked", "clutter", "cramped", "blocked", "in slot", "no room",
            "too few blocks", "noisy image", "release blocked", "slot taken" (a block being
            lowered into its slot stopped on something there), "occluded" (something stood
            between the camera and the scene), "unlike" (a frame shows the build otherwise
            than believed about a placed block) or "cannot finish" (blocks the structure
            needs are not in the cell).
        slot, block: what it concerned, where known.
        detail: what was seen, in words.
        at_timestep: the loop's timesteps when it was noticed.
        where: the world point (m) of what was seen, for a claim that something lies where
            the robot believed nothing (a surface higher than the build believed, a block
            lying on the build or in an empty slot, clutter); None for the others.
        confirmed: in simulation, the scorer's truth on the claim at that moment: about a
            slot (`episode.SLOT_CLAIMS`), True where something was wrong there; about a
            point (`where`), True where a block out of every slot lay there; that the cell
            holds too few blocks (`episode.COUNT_CLAIMS`), True where it did; False where the
            truth found none of these (a false alarm); None for a claim no truth judges.
    """

    trigger: str
    slot: str | None
    block: str | None
    detail: str
    at_timestep: int
    confirmed: bool | None = None
    where: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class InspectionRecord:
    """One placement, judged twice: by the robot from its camera, by the scorer from truth."""

    slot: str
    block: str
    robot_ok: bool
    truth_ok: bool
    reason: str | None = None
    at_timestep: int = 0
    #: the robot could not tell where the block is: something rests on it (`Verdict.hidden`)
    hidden: bool = False


@dataclass(frozen=True)
class FaultRecord:
    """One injected fault and what became of it.

    Attributes:
        kind: a name in `assemblyrl.sim.faults.FAULT_KINDS`.
        at_timestep: the episode's timestep when it was injected.
        detail: what was done, in words.
        effective: it put something wrong: a slip or nudge that left its block within
            tolerance (the scorer's check at the next inspection) did not, nor noise on a
            frame of the build (only its depth is used); there was nothing to notice.
        detected: the robot noticed it: a symptom of its kind about the same slot (or, for a
            fault about no slot, about none), within `episode.NOTICE_WINDOW` after it.
        trigger: what it noticed (a `Recovery.trigger`), if anything.
        recovered: the robot noticed it, carried on and built the structure.
        block: the block it concerns (the simulator's id), if one.
        slot: the slot it concerns (the one its block was carried to or placed in), if one.
        slots: the other slots it concerns (an added block resting on the blocks of two).
        noticed_after: timesteps from the fault to the noticing.
        recovered_after: timesteps from the fault until the robot and the scorer next found
            its slot holding a block in tolerance.
    """

    kind: str
    at_timestep: int
    detail: str
    effective: bool
    detected: bool
    trigger: str | None
    recovered: bool
    block: str | None = None
    slot: str | None = None
    slots: tuple[str, ...] = ()
    noticed_after: int | None = None
    recovered_after: int | None = None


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
        inspections: each placement, the robot's verdict beside the scorer's.
        recoveries: what the robot noticed going wrong.
        faults: the faults injected, and whether each was detected and recovered from.
        unexplained: the recoveries no injected fault explains (`episode.explains`): without
            faults, everything it noticed.
        extra_timesteps: timesteps spent because of faults (part of `timesteps`).
        predicted_timesteps: the plan's cost on the learned cost model, where one was used.
        cost_failures: moves that failed while the cost model was measured (each charged a
            penalty, not a measured cost), as "segment key: reason".
        batches: how many batches the loose blocks came in (1: all lay there at the start;
            more: the pick area was refilled, `assemblyrl.feeding`).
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
    inspections: tuple[InspectionRecord, ...] = ()
    recoveries: tuple[Recovery, ...] = ()
    faults: tuple[FaultRecord, ...] = ()
    unexplained: tuple[Recovery, ...] = ()
    extra_timesteps: int = 0
    batches: int = 1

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
            "extra_timesteps": self.extra_timesteps,
            "batches": self.batches,
            "faults": [asdict(fault) for fault in self.faults],
            "unexplained": [asdict(recovery) for recovery in self.unexplained],
            "recoveries": [asdict(recovery) for recovery in self.recoveries],
            "inspections": [asdict(inspection) for inspection in self.inspections],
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
    verdicts: Confusion
    faults_injected: int
    faults_effective: int
    faults_detected: int
    faults_recovered: int
    mean_extra_timesteps: float


@dataclass(frozen=True)
class Confusion:
    """The robot's verdicts against the scorer's over every placement.

    Attributes:
        both_ok: the robot and the truth say the block is within tolerance.
        missed: the robot says so, the truth does not (a fault it did not see).
        false_alarm: the robot says it is not, the truth says it is.
        both_failed: both say it is not.
        hidden_in_place, hidden_out_of_place: the robot could not tell (something rests on
            the block: it takes that off to look), with the block within tolerance or not;
            no claim either way, so in none of the four above.
    """

    both_ok: int = 0
    missed: int = 0
    false_alarm: int = 0
    both_failed: int = 0
    hidden_in_place: int = 0
    hidden_out_of_place: int = 0

    @property
    def total(self) -> int:
        """The verdicts that said whether a block is in place."""
        return self.both_ok + self.missed + self.false_alarm + self.both_failed

    @property
    def agreement(self) -> float | None:
        """The fraction of placements the two verdicts agree on (None without any)."""
        return (self.both_ok + self.both_failed) / self.total if self.total else None

    @property
    def alarm_precision(self) -> float | None:
        """Of the robot's verdicts that a block is out of place, the share the truth confirms
        (None without any)."""
        alarms = self.both_failed + self.false_alarm
        return self.both_failed / alarms if alarms else None

    @property
    def alarm_recall(self) -> float | None:
        """Of the blocks the truth finds out of place when looked at, the share the robot
        said were (None without any)."""
        wrong = self.both_failed + self.missed
        return self.both_failed / wrong if wrong else None

    @classmethod
    def of(cls, inspections: Sequence[InspectionRecord]) -> Confusion:
        count = {(robot, truth): 0 for robot in (True, False) for truth in (True, False)}
        hidden = {True: 0, False: 0}
        for i in inspections:
            if i.hidden and not i.robot_ok:
                hidden[i.truth_ok] += 1
            else:
                count[(i.robot_ok, i.truth_ok)] += 1
        return cls(
            count[(True, True)],
            count[(True, False)],
            count[(False, True)],
            count[(False, False)],
            hidden[True],
            hidden[False],
        )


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
        verdicts=Confusion.of([i for r in records for i in r.inspections]),
        faults_injected=sum(len(r.faults) for r in records),
        faults_effective=sum(f.effective for r in records for f in r.faults),
        faults_detected=sum(f.detected for r in records for f in r.faults),
        faults_recovered=sum(f.recovered for r in records for f in r.faults),
        mean_extra_timesteps=statistics.fmean(r.extra_timesteps for r in records) if n else 0.0,
    )


@dataclass(frozen=True)
class Noticing:
    """How well the robot noticed one kind of fault over some episodes.

    Attributes:
        injected, effective: the faults of the kind injected, and those that put something
            wrong (`FaultRecord.effective`).
        noticed: the effective ones the robot noticed (`FaultRecord.detected`).
        unexplained: noticings of one of the kind's symptoms that no injected fault explains,
            in the episodes that injected the kind.
        false_alarms: those of them the truth did not confirm (`Recovery.confirmed`): a
            claim about a slot the scorer found nothing wrong at, or that something lies at a
            point where no block out of its slot lay; a claim about neither (no truth judges
            those) counts as false.
        recall: noticed / effective (None without an effective fault).
        precision: the share of claims that were right: (noticed + unexplained -
            false_alarms) / (noticed + unexplained) (None without any noticing); a claim no
            fault explains is right where it saw something really wrong (a block a displaced
            one knocked, a placement of the robot's own that went wrong).
        median_notice_timesteps: from a fault to its noticing.
        median_recovery_timesteps: from a fault to its slot found in tolerance again.
    """

    injected: int
    effective: int
    noticed: int
    unexplained: int
    false_alarms: int
    recall: float | None
    precision: float | None
    median_notice_timesteps: float | None
    median_recovery_timesteps: float | None


def noticing(records: Sequence[EpisodeRecord], symptoms: dict) -> dict[str, Noticing]:
    """Per fault kind injected in `records`, how well the robot noticed it (`symptoms`: each
    kind's triggers, `faults.SYMPTOMS`)."""
    out = {}
    kinds = sorted({f.kind for r in records for f in r.faults})
    for kind in kinds:
        runs = [r for r in records if any(f.kind == kind for f in r.faults)]
        faults = [f for r in runs for f in r.faults if f.kind == kind]
        effective = [f for f in faults if f.effective]
        noticed = [f for f in effective if f.detected]
        unexplained = [u for r in runs for u in r.unexplained if u.trigger in symptoms[kind]]
        false_alarms = sum(u.confirmed is not True for u in unexplained)
        times = [f.noticed_after for f in noticed if f.noticed_after is not None]
        settled = [f.recovered_after for f in noticed if f.recovered_after is not None]
        claims = len(noticed) + len(unexplained)
        out[kind] = Noticing(
            injected=len(faults),
            effective=len(effective),
            noticed=len(noticed),
            unexplained=len(unexplained),
            false_alarms=false_alarms,
            recall=len(noticed) / len(effective) if effective else None,
            precision=(claims - false_alarms) / claims if claims else None,
            median_notice_timesteps=statistics.median(times) if times else None,
            median_recovery_timesteps=statistics.median(settled) if settled else None,
        )
    return out

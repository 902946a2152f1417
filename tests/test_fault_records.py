"""Which injected fault the robot noticed: matched strictly (a symptom of its kind, about its
own slot, within a bounded time), one symptom a fault, none for a fault that changed nothing;
and what no fault explains is kept apart."""

from assemblyrl.episode import NOTICE_WINDOW, fault_records
from assemblyrl.metrics import InspectionRecord, Recovery
from assemblyrl.sim.faults import Injected


def test_a_nudge_that_left_its_block_in_tolerance_takes_no_symptom_from_a_later_one():
    injected = [
        Injected("nudge", 100, "block B1 turned +12°", block="B1", slot="L1-a"),
        Injected("nudge", 300, "block B2 pushed 26 mm", block="B2", slot="L1-b"),
    ]
    inspections = [
        InspectionRecord("L1-a", "B1", True, True, at_timestep=110),
        InspectionRecord("L1-b", "B2", False, False, at_timestep=310),
        InspectionRecord("L1-b", "B2", True, True, at_timestep=420),
    ]
    noticed = [Recovery("misplaced", "L1-b", "B2", "ended 26 mm from its slot", 310)]
    (first, second), unexplained = fault_records(
        injected, noticed, inspections, start=0, built=True
    )
    assert not first.effective and not first.detected and first.trigger is None
    assert second.effective and second.detected and second.trigger == "misplaced"
    assert second.recovered and second.noticed_after == 10 and second.recovered_after == 120
    assert unexplained == ()


def test_a_nudge_found_by_the_look_again_after_a_drop_is_noticed_as_knocked():
    injected = [Injected("nudge", 100, "block B1 pushed 20 mm", block="B1", slot="L1-a")]
    inspections = [InspectionRecord("L1-a", "B1", True, False, at_timestep=105)]  # missed then
    noticed = [Recovery("knocked", "L1-a", "B1", "ended 20 mm from its slot", 200)]
    (fault,), _ = fault_records(injected, noticed, inspections, start=0, built=True)
    assert fault.detected and fault.trigger == "knocked"


def test_a_symptom_about_another_slot_or_too_late_does_not_notice_a_fault():
    injected = [Injected("drop", 100, "block B3 let go", block="B3", slot="L2-a")]
    noticed = [
        Recovery("missing", "L1-a", "D1", "knocked by the falling block", 150),  # elsewhere
        Recovery("dropped", "L2-a", "D3", "the fingers closed on nothing", 101 + NOTICE_WINDOW),
    ]
    (fault,), unexplained = fault_records(injected, noticed, [], start=0, built=False)
    assert fault.effective and not fault.detected and fault.noticed_after is None
    assert unexplained == tuple(noticed)


def test_a_frame_s_fault_is_noticed_by_a_symptom_about_no_slot():
    injected = [Injected("miss", 40, "block B2 painted out of the frame", block="B2")]
    noticed = [
        Recovery("missing", "L1-a", "D1", "not where it was placed", 45),  # a slot's: not it
        Recovery("too few blocks", None, None, "5 of 6 blocks seen", 60),
        Recovery("too few blocks", None, None, "5 of 6 blocks seen", 70),  # the next view's
    ]
    (fault,), unexplained = fault_records(injected, noticed, [], start=0, built=True)
    assert fault.detected and fault.trigger == "too few blocks" and fault.noticed_after == 20
    assert fault.recovered_after is None  # no slot to see settled
    # both views a block short are the miss's doing; the look at slot L1-a is no symptom of it
    assert [r.trigger for r in unexplained] == ["missing"]


def test_the_robot_s_alarms_are_scored_against_the_truth_at_each_look():
    from assemblyrl.metrics import Confusion

    inspections = [
        InspectionRecord("L1-a", "B1", False, False),  # out of place, said so
        InspectionRecord("L1-b", "B2", False, True),  # a false alarm
        InspectionRecord("L2-a", "B3", True, False),  # missed
        InspectionRecord("L2-b", "B4", False, False),
        InspectionRecord("L3-a", "B5", True, True),
    ]
    verdicts = Confusion.of(inspections)
    assert verdicts.alarm_precision == 2 / 3 and verdicts.alarm_recall == 2 / 3
    # "something rests on it": the robot cannot tell, and says neither (it looks again)
    hidden = [InspectionRecord("L1-a", "B1", False, True, "hidden", hidden=True)]
    both = Confusion.of([*inspections, *hidden])
    assert (both.hidden_in_place, both.false_alarm, both.total) == (1, 1, 5)
    assert both.alarm_precision == 2 / 3
    assert Confusion.of(inspections[-1:]).alarm_precision is None
    assert Confusion.of(inspections[-1:]).alarm_recall is None


def test_an_added_block_resting_across_two_slots_is_noticed_about_either():
    injected = [Injected("add", 50, "block X1 dropped", True, "X1", "L3-a", slots=("L3-b",))]
    noticed = [Recovery("covered", "L3-b", "D4", "something rests on it", 60)]
    (fault,), unexplained = fault_records(injected, noticed, [], start=0, built=True)
    assert fault.detected and fault.trigger == "covered" and unexplained == ()


def test_precision_counts_a_claim_no_fault_explains_as_right_only_where_the_truth_agrees():
    from assemblyrl.metrics import EpisodeRecord, FaultRecord, noticing

    fault = FaultRecord("displace", 100, "block B2 moved 30 mm", True, True, "knocked", True)
    unexplained = (
        # the block the displaced one pushed: out of place, truly
        Recovery("knocked", "L1-b", "D3", "ended 9 mm from its slot", 120, confirmed=True),
        Recovery("misplaced", "L2-a", "D4", "ended 6 mm from its slot", 140, confirmed=False),
        Recovery("unlike", None, None, "no slot: no truth judges it", 150),
        Recovery("occluded", None, None, "not a symptom of a displacement", 160),
    )
    record = EpisodeRecord(
        seed=0, success=True, timesteps=200, dt=0.0, order=(), steps=(), blocks=(),
        faults=(fault,), unexplained=unexplained,
    )  # fmt: skip
    ((kind, n),) = noticing([record], {"displace": ("knocked", "misplaced", "unlike")}).items()
    assert kind == "displace" and (n.noticed, n.unexplained, n.false_alarms) == (1, 3, 2)
    assert n.recall == 1.0 and n.precision == 2 / 4

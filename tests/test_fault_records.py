"""Which injected fault the robot noticed: matched by time and symptom, one symptom a fault,
and none for a fault that changed nothing."""

from assemblyrl.episode import fault_records
from assemblyrl.metrics import InspectionRecord, Recovery
from assemblyrl.sim.faults import Injected


def test_a_nudge_that_left_its_block_in_tolerance_takes_no_symptom_from_a_later_one():
    injected = [
        Injected("nudge", 100, "block B1 turned +12°"),  # the next look: still within tolerance
        Injected("nudge", 300, "block B2 pushed 26 mm"),
    ]
    inspections = [
        InspectionRecord("L1-a", "B1", True, True, at_timestep=110),
        InspectionRecord("L1-b", "B2", False, False, at_timestep=310),
    ]
    noticed = [Recovery("misplaced", "L1-b", "B2", "ended 26 mm from its slot", 310)]
    first, second = fault_records(injected, noticed, inspections, start=0, built=True)
    assert not first.effective and not first.detected and first.trigger is None
    assert second.effective and second.detected and second.trigger == "misplaced"
    assert second.recovered


def test_a_nudge_found_by_the_look_again_after_a_drop_is_noticed_as_knocked():
    injected = [Injected("nudge", 100, "block B1 pushed 20 mm")]
    inspections = [InspectionRecord("L1-a", "B1", True, False, at_timestep=105)]  # missed then
    noticed = [Recovery("knocked", "L1-a", "B1", "ended 20 mm from its slot", 200)]
    (fault,) = fault_records(injected, noticed, inspections, start=0, built=True)
    assert fault.detected and fault.trigger == "knocked"

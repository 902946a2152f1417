"""`plan`'s totals over batches are the sums of the parts it prints, not re-rounded sums."""

from assemblyrl.experiments.sequencing import _joined, _plan_json, _summed
from assemblyrl.planning.problem import Plan


def test_the_total_is_the_sum_of_the_printed_parts():
    # the case: 370.257 + 347.115 printed, 717.373 total from the unrounded 717.3728
    parts = [Plan((("a", "s1"),), 370.2574, 370.2574), Plan((("b", "s2"),), 347.1154, 347.1154)]
    whole = _plan_json(_joined(parts))
    printed = [_plan_json(p) for p in parts]
    assert [p["cost_timesteps"] for p in printed] == [370.257, 347.115]
    assert whole["cost_timesteps"] == 717.372 == round(sum(p["cost_timesteps"] for p in printed), 3)
    assert whole["lower_bound_timesteps"] == 717.372
    assert whole["proven_optimal"] and all(p["proven_optimal"] for p in printed)
    assert _summed([370.2574, 347.1154]) == 717.372


def test_one_batch_is_reported_as_it_is_and_a_missing_part_leaves_no_total():
    plan = Plan((("a", "s1"), ("b", "s2")), 412.34567, None)
    assert _joined([plan]) == plan
    assert _summed([412.34567]) == 412.34567
    assert _summed([412.3, None]) is None
    assert _joined([plan, plan]).lower_bound is None

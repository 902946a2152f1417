"""The learned cost model's bookkeeping, with a fake measurer (no simulator)."""

import json

import pytest

from assemblyrl.errors import AssemblyWarning
from assemblyrl.planning.costs import MeasuredCost
from assemblyrl.planning.problem import HOME


class FakeMeasurer:
    def __init__(self):
        self.calls = []

    def reach(self, location, block, slot):
        self.calls.append(("reach", location, block))
        return 10 if location == HOME else 5

    def pick(self, block, slot):
        self.calls.append(("pick", block))
        return 20

    def carry(self, block, slot):
        self.calls.append(("carry", block, slot))
        return {"s1": 7, "s2": 9}[slot]

    def place(self, slot):
        self.calls.append(("place", slot))
        return 15

    def close(self):
        self.calls.append(("close",))


def test_cost_is_the_sum_of_its_four_segments_each_measured_once(tmp_path):
    fake = FakeMeasurer()
    model = MeasuredCost(lambda: fake, path=tmp_path / "c.json")
    assert model(HOME, "A", "s1") == 10 + 20 + 7 + 15
    assert model("s1", "A", "s2") == 5 + 20 + 9 + 15
    assert model(HOME, "A", "s1") == 52
    assert fake.calls.count(("pick", "A")) == 1  # shared between the two costs
    assert len(fake.calls) == 7 and model.measured == 7
    model.close()
    assert fake.calls[-1] == ("close",)
    saved = json.loads((tmp_path / "c.json").read_text())["segments"]
    assert saved["carry"] == {"A|s1": 7, "A|s2": 9}
    assert saved["reach"] == {"home|A|0": 10, "s1|A|0": 5}


def test_reach_and_pick_are_measured_per_grasp():
    fake = FakeMeasurer()
    # carrying A to s2 needs the block's other symmetric grasp
    model = MeasuredCost(lambda: fake, grasp=lambda block, slot: int(slot == "s2"))
    model(HOME, "A", "s1")
    model(HOME, "A", "s2")
    assert fake.calls.count(("pick", "A")) == 2
    assert set(model.tables["pick"]) == {"A|0", "A|1"}


def test_a_saved_model_needs_no_simulator(tmp_path):
    path = tmp_path / "c.json"
    first = MeasuredCost(FakeMeasurer, path=path)
    first(HOME, "A", "s1")
    first.close()

    def no_simulator():
        raise AssertionError("the cached table should have answered")

    again = MeasuredCost.cached(path, no_simulator)
    assert again(HOME, "A", "s1") == 52
    assert again.measured == 0


def test_a_damaged_cache_is_measured_again(tmp_path):
    path = tmp_path / "c.json"
    path.write_text("{not json")
    with pytest.warns(AssemblyWarning, match="safe to delete"):
        model = MeasuredCost.cached(path, FakeMeasurer)
    assert model(HOME, "A", "s2") == 54
    model.close()
    assert json.loads(path.read_text())["segments"]["place"] == {"s2": 15}


def test_unmeasured_segment_without_a_simulator_is_an_error():
    with pytest.raises(KeyError, match="never measured"):
        MeasuredCost(None)(HOME, "A", "s1")

"""The learned cost model's cache: validated on read, rebuilt when bad, never holding failures."""

from __future__ import annotations

import json
import re
import warnings

import pytest

from assemblyrl.errors import AssemblyWarning
from assemblyrl.planning.costs import (
    CACHE_VERSION,
    FAILURE_PENALTY,
    MeasuredCost,
    MeasurementFailed,
    SegmentFailure,
)
from assemblyrl.planning.problem import HOME

KEY = "costs-panda-0123456789abcdef"
SEGMENTS = {
    "reach": {"home|A|0": 10},
    "pick": {"A|0": 20},
    "carry": {"A|s1": 7},
    "place": {"s1": 15},
}


class Measurer:
    """Every segment takes a fixed time; `fail` names the segments that cannot be done."""

    def __init__(self, fail: tuple[str, ...] = ()) -> None:
        self.fail = fail
        self.calls: list[str] = []

    def _do(self, name: str, steps: int) -> int:
        self.calls.append(name)
        if name in self.fail:
            raise MeasurementFailed(f"{name} failed:\n  the fingers closed on nothing", 7)
        return steps

    def reach(self, location, block, slot):
        return self._do("reach", 10)

    def pick(self, block, slot):
        return self._do("pick", 20)

    def carry(self, block, slot):
        return self._do("carry", 7)

    def place(self, slot):
        return self._do("place", 15)


def valid_cache(**changes) -> dict:
    return {"version": CACHE_VERSION, "meta": {"key": KEY}, "segments": SEGMENTS, **changes}


def one_line_naming(record, path) -> str:
    message = str(record.message)
    assert "\n" not in message and str(path) in message
    return message


def test_a_valid_cache_is_used_silently(tmp_path):
    path = tmp_path / f"{KEY}.json"
    path.write_text(json.dumps(valid_cache()))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = MeasuredCost.cached(path, lambda: pytest.fail("measured again"))
        assert model(HOME, "A", "s1") == 52


def test_segments_measured_to_the_physics_step_are_read_back(tmp_path):
    path = tmp_path / f"{KEY}.json"
    path.write_text(json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0": 20.35}})))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = MeasuredCost.cached(path, lambda: pytest.fail("measured again"))
        assert model(HOME, "A", "s1") == pytest.approx(52.35)


@pytest.mark.parametrize(
    "content",
    [
        "",
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0": float("nan")}})),
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0": 0.01}})),
        "{not json",
        "[]",
        json.dumps({"segments": []}),  # raised AttributeError before
        json.dumps({"segments": {"reach": {"home|A|0": "ten"}}}),
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0": "20"}})),
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0": -3}})),
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0": True}})),
        # zero and absurd costs passed before, then divided by zero or overflowed a float
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0": 0}})),
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0": 10**30}})),
        json.dumps(valid_cache()).replace(": 10}", ": 1" + "0" * 400 + "}"),  # 10^400
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": {"A|0|9|9": 20}})),
        json.dumps(valid_cache(segments={**SEGMENTS, "pick": [20]})),
        json.dumps(valid_cache(segments={"reach": {}, "pick": {}})),
        json.dumps(valid_cache(segments={**SEGMENTS, "wave": {}})),
        json.dumps({"segments": SEGMENTS}),  # the unversioned format, which cached failures
        json.dumps(valid_cache(version=CACHE_VERSION + 1)),
        json.dumps(valid_cache(version=True)),
        json.dumps(valid_cache(meta={"key": "costs-panda-another-scene"})),
        json.dumps(valid_cache(meta=None)),
        "[" * 50000 + "]" * 50000,
        "\x00\xff\xfe garbage",
    ],
)
def test_a_bad_or_stale_cache_is_measured_again_with_a_warning(tmp_path, content):
    path = tmp_path / f"{KEY}.json"
    path.write_text(content, encoding="latin-1")
    fake = Measurer()
    with pytest.warns(AssemblyWarning, match="cache") as records:
        model = MeasuredCost.cached(path, lambda: fake)
    message = one_line_naming(records[0], path)
    assert "rebuilt" in message and "safe to delete" in message
    assert model(HOME, "A", "s1") == 52
    assert fake.calls == ["reach", "pick", "carry", "place"]
    model.close()
    assert json.loads(path.read_text()) == valid_cache()  # rewritten whole, versioned


def test_a_folder_in_the_caches_place_is_warned_about_twice_and_never_fatal(tmp_path):
    path = tmp_path / f"{KEY}.json"
    path.mkdir()
    with pytest.warns(AssemblyWarning) as records:
        model = MeasuredCost.cached(path, Measurer)
        assert model(HOME, "A", "s1") == 52
        model.close()  # cannot write over a folder: the costs are used, not kept
    messages = [one_line_naming(r, path) for r in records]
    assert "is a folder" in messages[0] and "cannot write" in messages[1]
    assert path.is_dir()


def test_the_key_defaults_to_the_file_name_and_is_stored(tmp_path):
    path = tmp_path / f"{KEY}.json"
    model = MeasuredCost(Measurer, path=path)
    assert model.key == KEY
    model(HOME, "A", "s1")
    model.close()
    assert json.loads(path.read_text())["meta"] == {"key": KEY}
    other = MeasuredCost(Measurer, path=tmp_path / "c.json", key="mine")
    other(HOME, "A", "s1")
    other.close()
    with pytest.warns(AssemblyWarning, match="measured for 'mine', not for 'yours'"):
        MeasuredCost.cached(tmp_path / "c.json", Measurer, key="yours")


def test_a_failed_segment_is_charged_a_penalty_reported_and_never_cached(tmp_path):
    path = tmp_path / f"{KEY}.json"
    fake = Measurer(fail=("pick",))
    model = MeasuredCost(lambda: fake, path=path)
    with pytest.warns(AssemblyWarning, match=re.escape("pick A|0 failed")) as records:
        cost = model(HOME, "A", "s1")
    one_line_naming(records[0], "pick A|0")
    assert cost == 10 + (7 + FAILURE_PENALTY) + 7 + 15
    assert model.failures == (
        SegmentFailure("pick", "A|0", "pick failed: the fingers closed on nothing"),
    )
    # the penalty is remembered for this model (planners ask many times), not re-measured
    assert model(HOME, "A", "s1") == cost and fake.calls.count("pick") == 1
    model.close()
    saved = json.loads(path.read_text())["segments"]
    assert saved == {
        "reach": {"home|A|0": 10},
        "pick": {},
        "carry": {"A|s1": 7},
        "place": {"s1": 15},
    }
    # a later run measures it again rather than trusting a penalty
    again = Measurer()
    assert MeasuredCost.cached(path, lambda: again)(HOME, "A", "s1") == 52
    assert again.calls == ["pick"]


def test_a_cache_that_cannot_be_written_is_a_warning(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    model = MeasuredCost(Measurer, path=blocker / "c.json")  # its folder is a file
    model(HOME, "A", "s1")
    with pytest.warns(AssemblyWarning, match="cannot write the cost cache"):
        assert model.save() is None


def test_a_change_in_behaviour_misses_the_scene_cache_and_the_same_code_hits_it(
    tmp_path, monkeypatch
):
    """The cost lab's cache is named by `scene_key`, which holds the behaviour version."""
    from assemblyrl import provenance
    from assemblyrl.sim.clock import MotionConfig
    from assemblyrl.sim.lab import scene_key
    from assemblyrl.sim.world import CellLayout
    from assemblyrl.skills import SkillParams
    from assemblyrl.structures import resolve_structure

    slots = resolve_structure("tower").slots

    def cost(measurer: Measurer) -> float:
        key = scene_key("panda", CellLayout(), slots, [], SkillParams(), MotionConfig())
        model = MeasuredCost.cached(tmp_path / f"costs-panda-{key}.json", lambda: measurer)
        try:
            return model(HOME, "A", "s1")
        finally:
            model.close()

    monkeypatch.setattr(provenance, "behaviour_version", lambda: "v1")
    first = Measurer()
    assert cost(first) == 52 and len(first.calls) == 4
    same = Measurer()
    assert cost(same) == 52 and same.calls == []  # the same code: the cache answers
    monkeypatch.setattr(provenance, "behaviour_version", lambda: "v2")
    other = Measurer()
    assert cost(other) == 52 and len(other.calls) == 4  # other code: measured again

"""Every request that takes a structure takes it in each form: a built-in's name, a file
(as a str or a Path), or a `Structure` object; what it writes down names it in JSON."""

from __future__ import annotations

import json

import pytest

from assemblyrl.errors import StructureError
from assemblyrl.experiments.live import LiveRequest, structure_config
from assemblyrl.experiments.runs import RunRequest, build_config
from assemblyrl.experiments.sequencing import CompareRequest, PlanRequest, TrainRequest
from assemblyrl.structures import Structure, save_structure, tower
from assemblyrl.types import Slot

TOWER = tower(2)


@pytest.fixture
def forms(tmp_path) -> dict[str, object]:
    path = tmp_path / "mine.yaml"
    save_structure(TOWER, path)
    return {"name": "tower:2", "str": str(path), "path": path, "structure": TOWER}


FORMS = ("name", "str", "path", "structure")


@pytest.mark.parametrize("form", FORMS)
def test_a_run_takes_each_form(forms, form):
    request = RunRequest(structure=forms[form], state="truth")
    assert build_config(request).structure == TOWER
    written = json.loads(json.dumps(request.to_json()))  # config.json: plain JSON
    if form == "structure":
        assert written["structure"]["name"] == "tower-2"
        assert [s["id"] for s in written["structure"]["slots"]] == list(TOWER.ids)
    else:
        assert written["structure"] == str(forms[form])


@pytest.mark.parametrize("form", FORMS)
def test_plan_train_and_compare_take_each_form(forms, form, tmp_path):
    spec = forms[form]
    assert PlanRequest(spec, planner="fixed").resolved == TOWER
    assert TrainRequest(spec, out=tmp_path / "train").resolved == TOWER
    assert CompareRequest(spec, (0,), ("fixed",)).resolved == TOWER


@pytest.mark.parametrize("form", FORMS)
def test_the_real_arm_takes_each_form(forms, form):
    request = LiveRequest("10.0.0.1", structure=forms[form], dry_run=True)
    assert structure_config(request, None).structure == TOWER
    json.dumps(request.to_json())


def test_a_bad_file_is_named_in_the_error(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("slots: 3\n", encoding="utf-8")
    for spec in (broken, str(broken)):
        with pytest.raises(StructureError, match=f"^{broken}: "):
            build_config(RunRequest(structure=spec, state="truth"))
        with pytest.raises(StructureError, match=f"^{broken}: "):
            PlanRequest(spec)


def test_a_structure_out_of_reach_names_the_structure():
    far = Structure("far", [Slot("a", (2.0, 0.0, 0.0075), 0.0)])  # beyond the arm's reach
    with pytest.raises(StructureError, match=r"slot 'a' is out of reach"):
        build_config(RunRequest(structure=far, state="truth"))
    with pytest.raises(StructureError, match=r"slot 'a' is out of reach"):
        PlanRequest(far)

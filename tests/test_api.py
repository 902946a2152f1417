"""`assemblyrl.build`: `assemblyrl run` from Python, with its defaults, checks and result."""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
from dataclasses import fields

import pytest

import assemblyrl
from assemblyrl.errors import ConfigError, StructureError
from assemblyrl.experiments import runs
from assemblyrl.experiments.runs import RunRequest
from assemblyrl.metrics import EpisodeRecord
from assemblyrl.structures import save_structure, tower


def test_importing_the_package_loads_neither_the_api_nor_the_simulator():
    code = (
        "import sys, assemblyrl; "
        "print([m for m in ('assemblyrl.api', 'assemblyrl.experiments.runs', 'pybullet', "
        "'torch', 'cv2') if m in sys.modules])"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_build_is_found_and_its_defaults_are_the_requests():
    assert "build" in dir(assemblyrl) and "build" in assemblyrl.__all__
    from assemblyrl import build

    parameters = inspect.signature(build).parameters
    for field in fields(RunRequest):
        assert parameters[field.name].default == field.default, field.name
    assert next(iter(parameters)) == "structure"
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = assemblyrl.nothing


def test_the_command_lines_defaults_are_the_requests_too():
    from assemblyrl.cli import build_parser
    from assemblyrl.cli.run import request

    assert request(build_parser().parse_args(["run"])) == RunRequest()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"planner": "clever"}, "unknown planner 'clever'"),
        ({"seed": -1}, "--seed must be at least 0"),
        ({"episodes": 0}, "--episodes must be at least 1"),
        ({"colour": "red"}, "build() has no option 'colour'; its options: robot, state"),
        ({"video": 3}, "--video must be a file or folder, got 3"),
        ({"inject": "drop,gremlin"}, "unknown fault kind (--inject) 'gremlin'"),
    ],
)
def test_bad_options_raise_one_line_before_any_work(options, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(runs, "run_episode", _no_episode)
    with pytest.raises(ConfigError) as refused:
        assemblyrl.build("tower:1", **options)
    assert message in str(refused.value) and "\n" not in str(refused.value)
    assert list(tmp_path.iterdir()) == []  # no run folder


def test_a_bad_structure_raises_before_any_work(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(runs, "run_episode", _no_episode)
    with pytest.raises(StructureError, match="'castle' is neither a built-in structure"):
        assemblyrl.build("castle", state="truth")
    assert list(tmp_path.iterdir()) == []


def _no_episode(*args, **kwargs):
    raise AssertionError("an episode ran")


def _fake_episode(config, seed, hooks=None):
    order = tuple((f"B{k}", slot.id) for k, slot in enumerate(config.structure.slots, 1))
    return EpisodeRecord(seed, True, 100, 0.04, order, (), ())


@pytest.mark.parametrize("form", ["name", "str", "path", "structure"])
def test_build_takes_each_form_of_structure(form, tmp_path, monkeypatch):
    monkeypatch.setattr(runs, "run_episode", _fake_episode)
    path = tmp_path / "mine.yaml"
    save_structure(tower(1), path)
    spec = {"name": "tower:1", "str": str(path), "path": path, "structure": tower(1)}[form]
    out = tmp_path / "run"
    result = assemblyrl.build(spec, state="truth", seed=3, episodes=2, out=out, progress=False)
    assert result.success and result.complete and result.structure == "tower-1"
    assert [r.seed for r in result.records] == [3, 4]
    assert result.out == out
    assert json.loads((out / "results.json").read_text()) == json.loads(
        json.dumps(result.to_json())
    )


@pytest.mark.sim
def test_build_assembles_a_structure_object(tmp_path, monkeypatch):
    monkeypatch.setenv("ASSEMBLYRL_CACHE", str(tmp_path / "cache"))  # costs measured anew
    result = assemblyrl.build(tower(1), state="truth", seed=4, out=tmp_path / "run")
    assert result.success, result.records[0].failure
    (record,) = result.records
    assert record.timesteps > 0 and {slot for _, slot in record.order} == {"L1-a", "L1-b"}
    assert all(inspection.truth_ok for inspection in record.inspections)
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["structure"]["name"] == "tower-1" and config["planner"] == "qlearning"


def test_the_documented_signature_is_builds():
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "python-api.md").read_text()
    block = page.split("```\nassemblyrl.build(", 1)[1].split("```", 1)[0]
    documented = " ".join(block.split()).replace("( ", "(")
    shown = str(inspect.signature(assemblyrl.build)).replace("'", "")
    for parameter in inspect.signature(assemblyrl.build).parameters.values():
        text = f"{parameter.name}={parameter.default!r}".replace("'", '"')
        assert text in documented, text
    assert documented.count("=") == shown.count("=")

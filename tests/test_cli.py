import json
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BAD = sorted((EXAMPLES / "bad").glob("*.yaml"))


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "assemblyrl.cli", *args], capture_output=True, text=True
    )


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_structure_files_give_one_line_and_exit_2(path, tmp_path):
    result = cli("run", "--structure", str(path), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("assemblyrl: error:")
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--structure", "nosuch.yaml"], "no such structure file"),
        (["--structure", "castle"], "neither a built-in structure"),
        (["--episodes", "0"], "--episodes"),
        (["--robot", "ur5"], "unknown robot"),
        (["--planner", "clever"], "unknown planner"),
        (["--state", "oracle"], "unknown state source"),
        (["--seed", "x"], "--seed"),
        (["--video", "a.mp4"], ".gif"),
    ],
)
def test_bad_options(args, message):
    result = cli("run", *args)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert message in result.stderr


def test_bad_input_keeps_earlier_results(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "results.json").write_text('{"earlier": true}')
    assert cli("run", "--structure", str(BAD[0]), "--out", str(out)).returncode == 2
    assert json.loads((out / "results.json").read_text()) == {"earlier": True}


@pytest.mark.sim
def test_a_run_whose_episode_did_not_build_exits_1_with_its_report(tmp_path):
    # every grip gives way and nothing is inspected: the episode fails, the run reports it
    result = cli("run", "--structure", "tower:1", "--state", "truth", "--planner", "fixed",
                 "--inject", "drop", "--fault-rate", "1", "--no-inspect", "--json",
                 "--out", str(tmp_path / "run"))  # fmt: skip
    assert result.returncode == 1, result.stderr
    report = json.loads(result.stdout)
    assert report["success_rate"] == 0.0
    assert "slipped out of the fingers" in report["runs"][0]["failure"]
    assert json.loads((tmp_path / "run" / "results.json").read_text())["complete"] is True


@pytest.mark.sim
def test_json_report(tmp_path):
    out = tmp_path / "run"
    result = cli("run", "--structure", "tower:1", "--seed", "4", "--episodes", "2", "--json",
                 "--out", str(out), "--video", str(out / "first.gif"))  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)  # stdout holds the JSON object and nothing else
    for key in ("structure", "robot", "state", "planner", "episodes", "success_rate",
                "mean_return", "mean_timesteps", "mean_assembly_time_s", "runs"):  # fmt: skip
        assert key in report
    assert report["episodes"] == 2 and len(report["runs"]) == 2
    steps = [r["timesteps"] for r in report["runs"]]
    assert report["mean_timesteps"] == pytest.approx(sum(steps) / 2)
    assert report["mean_return"] == pytest.approx(-sum(steps) / 2)
    run = report["runs"][0]
    assert run["seed"] == 4 and report["runs"][1]["seed"] == 5
    assert {"seed", "success", "timesteps", "assembly_time_s", "order", "blocks"} <= set(run)
    assert all(len(pair) == 2 for pair in run["order"])
    assert {"slot", "position_error_m", "yaw_error_deg", "standing"} <= set(run["blocks"][0])
    for r in report["runs"]:
        assert {b["slot"] for b in r["blocks"]} == {"L1-a", "L1-b"}  # one check per slot
        assert r["success"] == all(b["ok"] for b in r["blocks"])
    assert report["success_rate"] == sum(r["success"] for r in report["runs"]) / 2
    assert json.loads((out / "results.json").read_text()) == report
    assert (out / "first.gif").stat().st_size > 10_000


def test_gui_without_a_display_is_a_clear_error(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    result = cli("run", "--gui", "--state", "truth")
    assert result.returncode == 2
    assert "--gui needs a display" in result.stderr

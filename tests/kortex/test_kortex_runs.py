"""Whole runs through the Kortex backend: the command line without the API, a dry run, and
a full tower built through the backend against the double, the double's arm a simulated
Gen3 in PyBullet whose camera serves rendered frames."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from assemblyrl.backends.kortex import KortexManipulator
from assemblyrl.cli import main

from .conftest import DOUBLE


def _cli(args, pythonpath: str | None = None, env_extra=None):
    import os

    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    env.update(env_extra or {})
    code = "import sys; from assemblyrl.cli import main; sys.exit(main())"
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, timeout=120
    )


def test_without_the_api_the_run_says_how_to_install_it():
    try:
        import kortex_api  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("Kinova's kortex_api is installed here")
    done = _cli(["run", "--backend", "kortex", "--robot-ip", "127.0.0.1"])
    assert done.returncode == 2
    assert "pip install https://artifactory.kinovaapps.com" in done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_a_dry_run_prints_the_poses_and_moves_nothing(tmp_path):
    out = tmp_path / "dry"
    env = {"ASSEMBLYRL_KORTEX_USER": "admin", "ASSEMBLYRL_KORTEX_PASSWORD": "admin"}
    args = ["run", "--backend", "kortex", "--robot-ip", "127.0.0.1", "--dry-run", "--out", str(out)]
    done = _cli(args, str(DOUBLE), env)
    assert done.returncode == 0, done.stderr
    assert "look 1 for blocks" in done.stdout and "lower into slot L3-b" in done.stdout
    assert "REFUSED" not in done.stdout and "nothing was sent" in done.stdout
    record = json.loads((out / "live.json").read_text())
    assert record["dry_run"] and len(record["planned"]) == 21 and not record["success"]
    assert "admin" not in (out / "config.json").read_text()


def test_a_dry_run_shows_a_pose_the_limits_refuse(tmp_path):
    env = {"ASSEMBLYRL_KORTEX_USER": "admin", "ASSEMBLYRL_KORTEX_PASSWORD": "admin"}
    args = [
        "run",
        "--backend",
        "kortex",
        "--robot-ip",
        "127.0.0.1",
        "--dry-run",
        "--out",
        str(tmp_path / "dry"),
        "--workspace",
        "0.15,0.7,-0.45,0.4,0.0,0.3",
    ]
    done = _cli(args, str(DOUBLE), env)
    assert done.returncode == 0, done.stderr
    assert "REFUSED: z = 0.405 m is outside the workspace" in done.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robot-ip", "127.0.0.1"], "--robot-ip does not apply to --backend sim"),
        (
            ["--backend", "kortex", "--robot-ip", "127.0.0.1", "--video", "a.gif"],
            "--video does not apply to --backend kortex",
        ),
        (["--backend", "kortex", "--robot-ip", "not an address"], "neither an IP address"),
        (["--backend", "kortex", "--robot-ip", "127.0.0.1", "--speed-scale", "2"], "--speed-scale"),
        (["--backend", "kortex", "--robot-ip", "127.0.0.1"], "needs its own calibration"),
        (
            ["--backend", "kortex", "--robot-ip", "127.0.0.1", "--workspace", "1,2"],
            "--workspace takes 6",
        ),
    ],
)
def test_bad_options_are_one_line_and_exit_2(kortex, capsys, args, message):
    assert main(["run", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


@pytest.mark.sim
def test_a_tower_builds_through_the_backend_against_the_double(kortex, tmp_path):
    from assemblyrl.backends.sim import SimManipulator
    from assemblyrl.episode import layout_blocks, set_up_cell
    from assemblyrl.experiments.calibration import CalibrationSetup, cached_model
    from assemblyrl.experiments.live import LiveRequest, run_on_arm, structure_config
    from assemblyrl.sim.scorer import verify
    from assemblyrl.sim.world import Cell
    from assemblyrl.vision.calibrate import save_model

    from .sim_arm import SimFrames, SimGen3

    api, _ = kortex
    calibration = save_model(cached_model(CalibrationSetup(robot="kinova")), tmp_path / "c.json")
    request = LiveRequest("127.0.0.1", calibration=calibration, out=tmp_path / "run")
    config = structure_config(request, None)
    with Cell("kinova", layout=config.layout) as cell:
        rng = np.random.default_rng(0)
        set_up_cell(cell, config.structure, layout_blocks(config.structure, config.layout, rng))
        sim = SimManipulator(cell)
        from kortex_api import _device

        device = _device.reset(arm=SimGen3(sim))

        def connect(credentials):
            return KortexManipulator(
                "127.0.0.1",
                credentials,
                request.workspace,
                request.speed_scale,
                SimFrames(sim),
                api=api,
            )

        result = run_on_arm(request, "admin", "admin", connect=connect)
        truth = verify(cell, config.structure, config.layout, config.tolerances)
    # the robot's own verdict, and the simulator's truth agrees with it
    assert result.success and result.failure is None and len(result.order) == 6
    assert all(check.ok for check in truth)
    # every move was a ReachPose inside the limits, the tool pointing down
    assert len(device.sent) >= 6 * 6
    assert all(abs(t[3]) == 180.0 and t[4] == 0.0 for t in device.sent)
    assert device.calls.count("BaseClient.ExecuteAction") == len(device.sent)
    assert device.calls[-1] == "TCPTransport.disconnect"
    record = json.loads(Path(tmp_path / "run" / "live.json").read_text())
    assert record["success"] and len(record["verdicts"]) >= 6


@pytest.mark.sim
def test_calibration_demonstrations_are_collected_on_the_arm(kortex):
    """The guided collection: the test plays the user (puts a block down, jogs the arm over
    it); each demonstration pairs the block's pixel with how far the tool was jogged."""
    from assemblyrl.backends.sim import SimManipulator
    from assemblyrl.experiments.calibration import CALIBRATION_BLOCK
    from assemblyrl.experiments.live import collect_on_arm
    from assemblyrl.sim.world import Cell, sample_layout
    from assemblyrl.skills import Action, Motion, Waypoint
    from assemblyrl.types import Pose
    from assemblyrl.viewpoints import look_views
    from assemblyrl.vision import fit_and_evaluate
    from assemblyrl.workcell import CellLayout

    from .sim_arm import SimFrames, SimGen3

    api, _ = kortex
    layout, rng = CellLayout(), np.random.default_rng(3)
    with Cell("kinova", layout=layout) as cell:
        sim = SimManipulator(cell)
        from kortex_api import _device

        _device.reset(arm=SimGen3(sim))
        cell.add_block("demo", CALIBRATION_BLOCK, Pose(*layout.pick_center, 0.0075))
        placed = []

        def user(prompt: str) -> str:
            if "put one block" in prompt:
                (pose,) = sample_layout([CALIBRATION_BLOCK], layout, rng)
                cell.place_block("demo", pose)
                placed.append(pose)
            else:  # jog the arm over it, as with the joystick
                above = Pose(placed[-1].x, placed[-1].y, 0.2, sim.tool_pose().yaw)
                sim.move(Waypoint(Action.MOVE, "jog", above, 0.2, motion=Motion.TRAVEL))
            return ""

        arm = KortexManipulator("127.0.0.1", _admin(), camera=SimFrames(sim), api=api)
        with arm:
            demos = collect_on_arm(arm, 6, ask=user, say=lambda _: None)
            observe = look_views(layout, arm)[0]  # where each sample was looked at from
    assert len(demos) == 6
    jogged = demos.displacements + np.array([observe.x, observe.y])  # where the tool went
    assert np.abs(jogged - np.array([(p.x, p.y) for p in placed])).max() < 0.003
    _, report = fit_and_evaluate(demos.pixels, demos.displacements, rng=0)
    assert report.score("linear").r2_x > 0.99 and report.score("linear").r2_y > 0.99


def _admin():
    from assemblyrl.backends.kortex import Credentials

    return Credentials("admin", "admin")


def test_a_person_is_asked_for_each_refill_and_may_stop_there():
    from assemblyrl.experiments.live import PersonFeeder
    from assemblyrl.structures import resolve_structure

    asked = []
    feeder = PersonFeeder(resolve_structure("wall:3x5"), ask=lambda p: asked.append(p) or "")
    assert feeder.refill(["C2-3", "C2-4", "C3-1"]) is None
    assert asked == [
        "lay 3 blocks (3 of 75 x 25 x 15 mm) in the pick area, apart, then press Enter "
        "(q to stop): "
    ]
    stopping = PersonFeeder(resolve_structure("wall:3x5"), ask=lambda p: "q")
    assert stopping.refill(["C2-3"]) == "stopped at the refill"


@pytest.mark.sim
def test_a_wall_of_14_is_built_on_the_arm_in_two_batches_a_person_refilling(kortex, tmp_path):
    from assemblyrl.backends.sim import SimManipulator
    from assemblyrl.episode import CellFeeder, layout_blocks, set_up_cell
    from assemblyrl.experiments.calibration import CalibrationSetup, cached_model
    from assemblyrl.experiments.live import LiveRequest, PersonFeeder, run_on_arm, structure_config
    from assemblyrl.feeding import feed_batches
    from assemblyrl.sim.scorer import verify
    from assemblyrl.sim.world import Cell
    from assemblyrl.vision.calibrate import save_model

    from .sim_arm import SimFrames, SimGen3

    api, _ = kortex
    calibration = save_model(cached_model(CalibrationSetup(robot="kinova")), tmp_path / "c.json")
    request = LiveRequest(
        "127.0.0.1", structure="wall:3x5", calibration=calibration, out=tmp_path / "run"
    )
    config = structure_config(request, None)
    first, second = feed_batches(config.structure, config.layout)
    with Cell("kinova", layout=config.layout) as cell:
        rng = np.random.default_rng(0)
        set_up_cell(
            cell, config.structure, layout_blocks(config.structure, config.layout, rng, first)
        )
        assert len(cell.blocks) == len(first)
        sim = SimManipulator(cell)
        from kortex_api import _device

        _device.reset(arm=SimGen3(sim))
        asked = []

        def person(prompt):  # the test lays the blocks where a person would
            asked.append(prompt)
            if len(asked) == 2:  # the first batch lies there already
                assert CellFeeder(cell, config.structure, 0).refill(second) is None
            return ""

        def connect(credentials):
            frames = SimFrames(sim)
            return KortexManipulator(
                "127.0.0.1", credentials, request.workspace, request.speed_scale, frames, api=api
            )

        feeder = PersonFeeder(config.structure, ask=person)
        result = run_on_arm(request, "admin", "admin", connect=connect, feeder=feeder)
        truth = verify(cell, config.structure, config.layout, config.tolerances)
    assert result.success and result.failure is None and len(result.order) == 14
    # asked for the first batch before anything moved, then for the second
    assert [p.split(" blocks")[0] for p in asked] == [f"lay {len(first)}", f"lay {len(second)}"]
    assert all(check.ok for check in truth)

"""The Kinova Gen3: our URDF against Kinova's kinematics, its limits, IK, camera and a tower."""

import math

import numpy as np
import pybullet as p
import pytest

from assemblyrl.backends.sim import SimManipulator
from assemblyrl.episode import run_episode
from assemblyrl.perception import view_move
from assemblyrl.pipeline import RunConfig
from assemblyrl.sim.kinematics import IKSolver
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.robots.base import LoadedArm
from assemblyrl.sim.world import Cell, observation_height
from assemblyrl.structures import resolve_structure
from assemblyrl.types import BlockSpec, Pose
from assemblyrl.vision import DetectParams, detect

pytestmark = pytest.mark.sim

# Kinova's Gen3 7-DOF kinematics as a product of exponentials, written out from Kinova's
# description (not read from our URDF): each joint's axis and a point on it, at zero angles,
# in the base frame (m), and the flange (end_effector_link) position there.
AXES = [(0, 0, -1), (0, 1, 0), (0, 0, -1), (0, 1, 0), (0, 0, -1), (0, 1, 0), (0, 0, -1)]
POINTS = [
    (0, 0, 0.15643),
    (0, -0.005375, 0.28481),
    (0, -0.01175, 0.49519),
    (0, -0.01813, 0.70557),
    (0, -0.02450, 0.91400),
    (0, -0.02468, 1.01993),
    (0, -0.02450, 1.12586),
]
FLANGE = (0, -0.02450, 1.18739)


def rotation(axis, angle) -> np.ndarray:
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def kinova_points(q) -> list[np.ndarray]:
    """Where each joint's point, and then the flange, are for joint angles `q` (base frame)."""
    R, t = np.eye(3), np.zeros(3)
    out = []
    for axis, point, angle in zip(AXES, POINTS, q, strict=True):
        out.append(R @ np.asarray(point) + t)
        turn = rotation(axis, angle)
        t = R @ (np.asarray(point) - turn @ np.asarray(point)) + t
        R = R @ turn
    out.append(R @ np.asarray(FLANGE) + t)
    return out


@pytest.fixture(scope="module")
def gen3():
    client = p.connect(p.DIRECT)
    model = ARMS["kinova"].model()
    body = p.loadURDF(model.urdf, useFixedBase=True, physicsClientId=client)
    yield client, body, model
    p.disconnect(client)


def test_forward_kinematics_match_kinovas_within_a_millimetre(gen3):
    client, body, _ = gen3
    names = {
        p.getJointInfo(body, j, client)[12].decode(): j for j in range(p.getNumJoints(body, client))
    }
    links = ["shoulder_link", "half_arm_1_link", "half_arm_2_link", "forearm_link",
             "spherical_wrist_1_link", "spherical_wrist_2_link", "bracelet_link",
             "end_effector_link"]  # fmt: skip
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 7)
        for j in range(7):
            p.resetJointState(body, j, q[j], physicsClientId=client)
        expected = kinova_points(q)
        for link, point in zip(links, expected, strict=True):
            got = p.getLinkState(body, names[link], computeForwardKinematics=True,
                                 physicsClientId=client)[4]  # fmt: skip
            assert np.linalg.norm(np.asarray(got) - point) < 1e-3, link


def test_limits_and_speeds_are_kinovas(gen3):
    client, body, model = gen3
    info = [p.getJointInfo(body, j, client) for j in range(7)]
    assert [i[1].decode() for i in info] == [f"joint_{k}" for k in range(1, 8)]
    for k in (0, 2, 4, 6):  # continuous: PyBullet loads them with lower > upper
        assert info[k][8] > info[k][9]
    for k, limit in ((1, 2.24), (3, 2.57), (5, 2.09)):
        assert info[k][8] == pytest.approx(-limit) and info[k][9] == pytest.approx(limit)
    assert [i[11] for i in info] == pytest.approx([1.3963] * 4 + [1.2218] * 3)
    assert model.velocity_limits == pytest.approx([i[11] for i in info])
    fingers = [p.getJointInfo(body, j, client) for j in model.finger_joints]
    assert sum(f[9] for f in fingers) == pytest.approx(model.max_opening) == 0.085


def test_the_models_links_and_camera_are_the_urdfs(gen3):
    client, body, model = gen3

    def name(link):
        return p.getJointInfo(body, link, client)[12].decode()

    assert name(model.ee_link) == "tool_link"
    assert [name(f) for f in model.finger_joints] == ["left_finger_link", "right_finger_link"]
    camera = next(j for j in range(p.getNumJoints(body, client)) if name(j) == "camera_color_frame")
    rng = np.random.default_rng(2)
    for _ in range(10):
        for j in range(7):
            p.resetJointState(body, j, rng.uniform(-2, 2), physicsClientId=client)
        tool = p.getLinkState(body, model.ee_link, computeForwardKinematics=True,
                              physicsClientId=client)  # fmt: skip
        eye = p.getLinkState(body, camera, computeForwardKinematics=True, physicsClientId=client)
        rotation = np.asarray(p.getMatrixFromQuaternion(tool[5])).reshape(3, 3)
        mounted = np.asarray(tool[4]) + rotation @ np.asarray(model.wrist_mount.offset)
        assert np.linalg.norm(mounted - np.asarray(eye[4])) < 1e-4
        # the camera looks along the tool axis
        seen = np.asarray(p.getMatrixFromQuaternion(eye[5])).reshape(3, 3)[:, 2]
        assert np.dot(seen, rotation[:, 2]) > 0.9999


def test_ik_reaches_random_reachable_poses():
    ik = IKSolver(LoadedArm(ARMS["kinova"].model(), -1))
    try:
        rng = np.random.default_rng(1)
        home, misses = np.asarray(ik.model.home), 0
        for _ in range(100):
            q = rng.uniform([-math.pi, -2.0, -math.pi, -2.4, -math.pi, -2.0, -math.pi],
                            [math.pi, 2.0, math.pi, 2.4, math.pi, 2.0, math.pi])  # fmt: skip
            position, quat = ik.forward(q)
            _, error, angle = ik.solve(position, quat, home)
            misses += error > 1e-3 or angle > math.radians(1)
        assert misses == 0
    finally:
        ik.close()


def test_the_wrist_camera_sees_the_whole_pick_area_past_the_fingers():
    with Cell("kinova") as cell:
        assert SimManipulator(cell).move(view_move(cell.observation_pose())).ok
        (cx, cy), (sx, sy) = cell.layout.pick_center, cell.layout.pick_size
        corners = [
            (cx + a * (sx / 2 - 0.04), cy + b * (sy / 2 - 0.02)) for a in (-1, 1) for b in (-1, 1)
        ]
        for i, (x, y) in enumerate([*corners, (cx, cy)]):
            cell.add_block(f"b{i}", BlockSpec(), Pose(x, y, 0.0075, 0.3))
        assert observation_height(cell.mount, cell.layout) == 0.55
        found = detect(cell.capture(), DetectParams(), channels="rgb")
        assert len(found.detections) == 5, [r.reason for r in found.rejected]


def test_the_gen3_builds_a_tower():
    record = run_episode(RunConfig(resolve_structure("tower"), robot="kinova", state="truth"), 100)
    assert record.success, record.failure
    assert all(b.position_error_m < 0.003 for b in record.blocks)

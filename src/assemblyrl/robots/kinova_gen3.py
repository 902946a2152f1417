"""The Kinova Gen3 7-DOF's facts: Kinova's limits and speeds, the vision module's camera, and
the hand and geometry of our own URDF (which `assemblyrl.sim.robots.kinova_gen3` loads).

`sim/robots/assets/kinova_gen3/gen3_2f85.urdf` is written from Kinova's published kinematics
(joint origins and axes, limits, speeds, link masses and inertias) with simple cylinders and
boxes for geometry; the gripper is a parallel two-finger hand in the manner of a Robotiq 2F-85
(85 mm stroke, 20-150 mm/s, 20-235 N) on the flange, its tool frame between the fingertips.
Pure data: the real-arm backend reads it without the simulator.
"""

from __future__ import annotations

import math
from importlib import resources

from assemblyrl.camera import Intrinsics, WristMount
from assemblyrl.robots.model import ArmModel
from assemblyrl.types import Reach, Vec3

GEN3_BASE: Vec3 = (-0.6, 0.0, 0.0)
URDF = "kinova_gen3/gen3_2f85.urdf"
#: links by name, in the order PyBullet numbers them in the URDF
LINKS = {"tool_link": 12, "end_effector_link": 7, "camera_color_frame": 8}
FINGERS = (10, 11)


def urdf_path() -> str:
    """The packaged URDF's path on disk (the simulator's asset: named here, not loaded, so
    reading the Gen3's facts imports nothing of the simulator)."""
    return str(resources.files("assemblyrl").joinpath("sim", "robots", "assets", URDF))


def _vertical_fov(focal_px: float, height: int) -> float:
    return 2 * math.degrees(math.atan(height / 2 / focal_px))


def gen3_model(base_position: Vec3 = GEN3_BASE) -> ArmModel:
    """The Gen3's facts: Kinova's limits and speeds; the hand and camera of the URDF."""
    large, small = 5.2, 10.0  # rad/s², Kinova's soft acceleration limits per actuator size
    return ArmModel(
        name="kinova",
        urdf=urdf_path(),
        base_position=base_position,
        arm_joints=(0, 1, 2, 3, 4, 5, 6),
        finger_joints=FINGERS,
        ee_link=LINKS["tool_link"],
        # gripper down 25 cm above the table, 40 cm in front of the base (IK of that pose)
        home=(0.0, 0.274, math.pi, -1.725, 0.0, -1.143, math.pi / 2),
        velocity_limits=(1.3963, 1.3963, 1.3963, 1.3963, 1.2218, 1.2218, 1.2218),
        acceleration_limits=(large,) * 4 + (small,) * 3,
        # Kinova publishes no jerk limit: a twentieth of a second to full acceleration
        jerk_limits=(20 * large,) * 4 + (20 * small,) * 3,
        # Kinova's Cartesian speed limit (0.5 m/s); it publishes no Cartesian acceleration or
        # jerk: those of a large actuator at half a metre (2.6 m/s², a twentieth of a second)
        cartesian_limits=(0.5, 2.6, 52.0),
        forces=(39.0, 39.0, 39.0, 39.0, 9.0, 9.0, 9.0),
        finger_force=40.0,
        finger_speed=0.075,  # each finger: the opening changes at the 2F-85's 150 mm/s
        max_opening=0.085,
        # the URDF's fingers: pads 14 mm thick and 22 mm wide, ending 8 mm below the tool point
        fingertip_depth=0.008,
        finger_inset=0.001,
        finger_thickness=0.014,
        finger_taper=0.0,
        finger_width=0.022,
        # A travel's accelerations roll a held block about its long axis between the pads,
        # which touch its sides over 9.5 mm only (force-limited fingers, wedged 0.4 mm apart):
        # in simulation up to 5 deg (2 mean), its lower edge 1.1 mm down, the block 0.4 mm
        # lower in the grip. Let go 0.5 mm over its support, it pressed on the course under it
        # and pushed a block there 4 mm (tower seed 11005, wall 11033).
        hang=0.0015,
        reach=Reach(base=base_position, min_radius=0.25, max_radius=0.75, max_height=0.6),
        max_payload=0.3,
        # The colour sensor on the bracelet, 56.4 mm off the tool axis and 145 mm up it, looks
        # along the tool axis. The image's narrow side runs along that offset, and the arm
        # looks turned a quarter turn, so the image's long side lies along the pick area's;
        # the fingertips (45 mm off the axis, 153 mm ahead, 16 degrees) stay out of its 31,
        # and from 0.55 m the pick area spans 28 of them.
        wrist_mount=WristMount(
            offset=(0.05639, 0.0, -0.14505),
            up_axis=(1.0, 0.0, 0.0),
            observe_yaw=math.pi / 2,
            observe_height=0.55,
        ),
        # the vision module's colour sensor as Kinova calibrates it (fx 1297.7 px at 1280 x
        # 720: 52.5 x 31.0 degrees), here at half that resolution
        camera=Intrinsics(640, 360, fov_y_deg=_vertical_fov(1297.7, 720)),
    )

from kortex_api.autogen.messages._message import Enum, Message

ActionEvent = Enum(ACTION_END=0, ACTION_ABORT=1, ACTION_PAUSE=2, ACTION_START=3, ACTION_FEEDBACK=4)
ACTION_END, ACTION_ABORT, ACTION_PAUSE, ACTION_START, ACTION_FEEDBACK = 0, 1, 2, 3, 4
ServoingMode = Enum(
    UNSPECIFIED_SERVOING_MODE=0, SINGLE_LEVEL_SERVOING=2, LOW_LEVEL_SERVOING=3, BYPASS_SERVOING=4
)
UNSPECIFIED_SERVOING_MODE, SINGLE_LEVEL_SERVOING, LOW_LEVEL_SERVOING, BYPASS_SERVOING = 0, 2, 3, 4
GripperMode = Enum(UNSPECIFIED_GRIPPER_MODE=0, GRIPPER_FORCE=1, GRIPPER_SPEED=2, GRIPPER_POSITION=3)
UNSPECIFIED_GRIPPER_MODE, GRIPPER_FORCE, GRIPPER_SPEED, GRIPPER_POSITION = 0, 1, 2, 3


class Pose(Message):
    FIELDS = {"x": 0.0, "y": 0.0, "z": 0.0, "theta_x": 0.0, "theta_y": 0.0, "theta_z": 0.0}


class CartesianSpeed(Message):
    FIELDS = {"translation": 0.0, "orientation": 0.0}


class CartesianTrajectoryConstraint(Message):
    FIELDS = {"speed": CartesianSpeed, "duration": 0.0}


class ConstrainedPose(Message):
    FIELDS = {"target_pose": Pose, "constraint": CartesianTrajectoryConstraint}


class Action(Message):
    FIELDS = {"name": "", "application_data": "", "reach_pose": ConstrainedPose}


class ActionHandle(Message):
    FIELDS = {"identifier": 0, "action_type": 0, "permission": 0}


class ActionNotification(Message):
    FIELDS = {"action_event": 0, "handle": ActionHandle, "abort_details": 0}


class NotificationOptions(Message):
    FIELDS = {"type": 0, "rate_m_sec": 0, "threshold_value": 0.0}


class NotificationHandle(Message):
    FIELDS = {"identifier": 0}


class ServoingModeInformation(Message):
    FIELDS = {"servoing_mode": 0}


class Finger(Message):
    FIELDS = {"finger_identifier": 0, "value": 0.0}


class Gripper(Message):
    FIELDS = {"finger": ("repeated", Finger)}


class GripperCommand(Message):
    FIELDS = {"mode": 0, "gripper": Gripper, "duration": 0}


class GripperRequest(Message):
    FIELDS = {"mode": 0}


class JointAngle(Message):
    FIELDS = {"joint_identifier": 0, "value": 0.0}


class JointAngles(Message):
    FIELDS = {"joint_angles": ("repeated", JointAngle)}

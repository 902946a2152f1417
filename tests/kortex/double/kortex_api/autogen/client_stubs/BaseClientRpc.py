from kortex_api import _device
from kortex_api.autogen.messages import Base_pb2
from kortex_api.Exceptions.KServerException import KServerException


class BaseClient:
    def __init__(self, router) -> None:
        self.router = router

    def _device(self, call: str):
        device = _device.device()
        device.record(f"BaseClient.{call}")
        if not device.session:
            raise KServerException("no session", 1, 11)
        return device

    def SetServoingMode(self, servoingmodeinformation) -> None:
        self._device("SetServoingMode").servoing = servoingmodeinformation.servoing_mode

    def OnNotificationActionTopic(self, callback, notificationoptions):
        handle = self._device("OnNotificationActionTopic").subscribe(callback)
        return Base_pb2.NotificationHandle(identifier=handle)

    def Unsubscribe(self, notificationhandle) -> None:
        self._device("Unsubscribe").unsubscribe(notificationhandle.identifier)

    def ExecuteAction(self, action) -> None:
        device = self._device("ExecuteAction")
        goal = action.reach_pose.target_pose
        target = (goal.x, goal.y, goal.z, goal.theta_x, goal.theta_y, goal.theta_z)
        speed = action.reach_pose.constraint.speed.translation
        if speed <= 0:
            raise KServerException("ReachPose with no speed", 2, 3)
        device.execute(target, speed)

    def Stop(self) -> None:
        self._device("Stop").stop()

    def ApplyEmergencyStop(self) -> None:
        self._device("ApplyEmergencyStop").stop()

    def SendGripperCommand(self, gripper_command) -> None:
        device = self._device("SendGripperCommand")
        if gripper_command.mode != Base_pb2.GRIPPER_POSITION:
            raise KServerException("the double knows position commands only", 2, 3)
        (finger,) = gripper_command.gripper.finger
        device.arm.grip(min(1.0, max(0.0, finger.value)))

    def GetMeasuredGripperMovement(self, gripper_request):
        device = self._device("GetMeasuredGripperMovement")
        measured = Base_pb2.Gripper()
        finger = measured.finger.add()
        finger.finger_identifier = 1
        finger.value = device.arm.finger()
        return measured

    def GetMeasuredCartesianPose(self):
        x, y, z, tx, ty, tz = self._device("GetMeasuredCartesianPose").arm.pose()
        return Base_pb2.Pose(x=x, y=y, z=z, theta_x=tx, theta_y=ty, theta_z=tz)

    def GetMeasuredJointAngles(self):
        angles = Base_pb2.JointAngles()
        for i, value in enumerate(self._device("GetMeasuredJointAngles").arm.joints):
            angle = angles.joint_angles.add()
            angle.joint_identifier, angle.value = i, value
        return angles

"""The double's arm and its switches (not a Kinova module: the tests' side of the double).

`DEVICE` is the one arm every client of the double talks to; `reset()` gives a fresh one. It
logs every call the backend makes (`calls`, "Service.Method"), and can be told to abort the
next action (`abort_next`), never end it (`hang_next`), drop the link once an action is under
way (`drop_link_next`), press Ctrl-C while an action runs (`interrupt_next`), or refuse a login
(any user not in `users`).
"""

from __future__ import annotations

import _thread
import math
import threading
import time

from kortex_api.Exceptions.KException import KException


class KinematicArm:
    """An arm with no physics: the tool goes to each target at the speed asked for, time
    compressed by `time_scale` (the tests' clock runs fast)."""

    def __init__(self, pose=(0.4, 0.0, 0.3, 180.0, 0.0, 90.0), time_scale: float = 0.01) -> None:
        self.tool = list(pose)
        self.position = 0.0  # gripper: 0 open, 1 closed
        self.time_scale = time_scale
        self.joints = [0.0, 15.0, 180.0, -100.0, 0.0, -65.0, 90.0]  # degrees

    def reach(self, target, speed: float, stopped: threading.Event) -> str | None:
        distance = math.dist(self.tool[:3], target[:3])
        seconds = distance / max(speed, 1e-3) * self.time_scale
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if stopped.wait(0.002):
                return "stopped"
        self.tool = list(target)
        return None

    def pose(self):
        return tuple(self.tool)

    def grip(self, value: float) -> None:
        self.position = value

    def finger(self) -> float:
        return self.position


class Device:
    def __init__(self, arm=None, users=None, addresses=("127.0.0.1", "192.168.1.10")) -> None:
        self.arm = arm if arm is not None else KinematicArm()
        self.users = {"admin": "admin"} if users is None else dict(users)
        self.addresses = set(addresses)
        self.calls: list[str] = []
        # the Web App's tool transform: the 2F-85's fingertips, as assemblyrl's model has it
        self.tool = (0.0, 0.0, 0.142, 0.0, 0.0, 90.0)
        self.sent: list[tuple[float, ...]] = []  # every ReachPose target, in order
        self.link_up = True
        self.connected = False
        self.session = False
        self.abort_next: str | None = None
        self.hang_next = False
        self.drop_link_next = False
        self.interrupt_next = False
        self.error_callbacks: list = []
        self._subscribers: dict[int, object] = {}
        self._next_handle = 1
        self._stopped = threading.Event()
        self._worker: threading.Thread | None = None

    def record(self, call: str) -> None:
        self.calls.append(call)
        if not self.link_up:
            raise KException(f"{call}: the connection to the device is lost")

    # -- notifications -----------------------------------------------------------------------

    def subscribe(self, callback) -> int:
        handle, self._next_handle = self._next_handle, self._next_handle + 1
        self._subscribers[handle] = callback
        return handle

    def unsubscribe(self, handle: int) -> None:
        self._subscribers.pop(handle, None)

    def notify(self, event: int, details: int = 0) -> None:
        from kortex_api.autogen.messages import Base_pb2

        note = Base_pb2.ActionNotification(action_event=event, abort_details=details)
        for callback in list(self._subscribers.values()):
            callback(note)

    # -- actions -----------------------------------------------------------------------------

    def execute(self, target, speed: float) -> None:
        from kortex_api.autogen.messages import Base_pb2

        self.sent.append(tuple(target))
        self._stopped.clear()
        abort, hang, drop, interrupt = (
            self.abort_next,
            self.hang_next,
            self.drop_link_next,
            self.interrupt_next,
        )
        self.abort_next, self.hang_next = None, False
        self.drop_link_next = self.interrupt_next = False

        def run() -> None:
            self.notify(Base_pb2.ACTION_START)
            if drop:
                self.link_up = False
                for callback in self.error_callbacks:
                    callback(KException("the connection to the device is lost"))
                return
            if interrupt:
                _thread.interrupt_main()
                return
            if hang:
                return
            if abort is not None:
                self.notify(Base_pb2.ACTION_ABORT, details=7)
                return
            failure = self.arm.reach(target, speed, self._stopped)
            self.notify(Base_pb2.ACTION_ABORT if failure else Base_pb2.ACTION_END)

        self._worker = threading.Thread(target=run, daemon=True)
        self._worker.start()

    def stop(self) -> None:
        self._stopped.set()


DEVICE = Device()


def reset(**options) -> Device:
    """A fresh arm for the next test (`Device`'s options)."""
    global DEVICE
    DEVICE = Device(**options)
    return DEVICE


def device() -> Device:
    return DEVICE

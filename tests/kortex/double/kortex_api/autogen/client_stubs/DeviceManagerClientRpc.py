from kortex_api import _device
from kortex_api.autogen.messages import DeviceConfig_pb2, DeviceManager_pb2


class DeviceManagerClient:
    def __init__(self, router) -> None:
        self.router = router

    def ReadAllDevices(self):
        _device.device().record("DeviceManagerClient.ReadAllDevices")
        handles = DeviceManager_pb2.DeviceHandles()
        for kind, identifier in ((DeviceConfig_pb2.BASE, 1), (DeviceConfig_pb2.VISION, 14)):
            handle = handles.device_handle.add()
            handle.device_type, handle.device_identifier = kind, identifier
        return handles

from kortex_api import _device
from kortex_api.autogen.messages import ControlConfig_pb2


class ControlConfigClient:
    def __init__(self, router) -> None:
        self.router = router

    def GetToolConfiguration(self):
        device = _device.device()
        device.record("ControlConfigClient.GetToolConfiguration")
        config = ControlConfig_pb2.ToolConfiguration(tool_mass=0.925)
        transform = config.tool_transform
        (transform.x, transform.y, transform.z) = device.tool[:3]
        (transform.theta_x, transform.theta_y, transform.theta_z) = device.tool[3:]
        return config

from kortex_api import _device
from kortex_api.autogen.messages import VisionConfig_pb2
from kortex_api.Exceptions.KServerException import KServerException


class VisionConfigClient:
    def __init__(self, router) -> None:
        self.router = router

    def GetIntrinsicParameters(self, sensoridentifier, deviceId=0):
        _device.device().record("VisionConfigClient.GetIntrinsicParameters")
        if deviceId != 14:
            raise KServerException(f"no vision device {deviceId}", 2, 5)
        # Kinova's calibration of the colour sensor at its default 1280 x 720
        got = VisionConfig_pb2.IntrinsicParameters()
        got.sensor = sensoridentifier.sensor
        got.resolution = VisionConfig_pb2.RESOLUTION_1280x720
        got.principal_point_x, got.principal_point_y = 640.0, 360.0
        got.focal_length_x = got.focal_length_y = 1297.7
        return got

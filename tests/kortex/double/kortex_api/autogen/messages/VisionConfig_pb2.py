from kortex_api.autogen.messages._message import Enum, Message

Sensor = Enum(SENSOR_UNSPECIFIED=0, SENSOR_COLOR=1, SENSOR_DEPTH=2)
SENSOR_UNSPECIFIED, SENSOR_COLOR, SENSOR_DEPTH = 0, 1, 2
Resolution = Enum(
    RESOLUTION_UNSPECIFIED=0,
    RESOLUTION_320x240=1,
    RESOLUTION_424x240=2,
    RESOLUTION_480x270=3,
    RESOLUTION_640x480=4,
    RESOLUTION_1280x720=5,
    RESOLUTION_1920x1080=6,
)
RESOLUTION_UNSPECIFIED = 0
RESOLUTION_320x240 = 1
RESOLUTION_424x240 = 2
RESOLUTION_480x270 = 3
RESOLUTION_640x480 = 4
RESOLUTION_1280x720 = 5
RESOLUTION_1920x1080 = 6


class SensorIdentifier(Message):
    FIELDS = {"sensor": 0}


class DistortionCoefficients(Message):
    FIELDS = {"k1": 0.0, "k2": 0.0, "k3": 0.0, "p1": 0.0, "p2": 0.0}


class IntrinsicParameters(Message):
    FIELDS = {
        "sensor": 0,
        "resolution": 0,
        "principal_point_x": 0.0,
        "principal_point_y": 0.0,
        "focal_length_x": 0.0,
        "focal_length_y": 0.0,
        "distortion_coeffs": DistortionCoefficients,
    }

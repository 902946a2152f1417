from kortex_api.autogen.messages._message import Message


class CartesianTransform(Message):
    FIELDS = {"x": 0.0, "y": 0.0, "z": 0.0, "theta_x": 0.0, "theta_y": 0.0, "theta_z": 0.0}


class ToolConfiguration(Message):
    FIELDS = {"tool_transform": CartesianTransform, "tool_mass": 0.0}

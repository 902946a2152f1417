from kortex_api.autogen.messages._message import Message


class DeviceHandle(Message):
    FIELDS = {"device_type": 0, "device_identifier": 0, "order": 0}


class DeviceHandles(Message):
    FIELDS = {"device_handle": ("repeated", DeviceHandle)}

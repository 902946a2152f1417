from kortex_api import _device


class RouterClientSendOptions:
    def __init__(self) -> None:
        self.andForget = False
        self.delay_ms = 0
        self.timeout_ms = 10000


class RouterClient:
    def __init__(self, transport, errorCallback=None) -> None:
        self.transport = transport
        self.errorCallback = errorCallback
        if errorCallback is not None:
            _device.device().error_callbacks.append(errorCallback)

    @staticmethod
    def basicErrorCallback(exception) -> None:
        print(f"_________ callback error _________ {exception}")

    def SetActivationStatus(self, status: bool) -> None:
        _device.device().calls.append(f"RouterClient.SetActivationStatus({status})")

from kortex_api import _device
from kortex_api.Exceptions.KException import KException


class TCPTransport:
    def connect(self, ip: str, port: int) -> None:
        device = _device.device()
        device.record("TCPTransport.connect")
        if ip not in device.addresses or port != 10000:
            raise KException(f"no Kortex device answers at {ip}:{port}")
        device.connected = True

    def disconnect(self) -> None:
        device = _device.device()
        device.calls.append("TCPTransport.disconnect")
        device.connected = False

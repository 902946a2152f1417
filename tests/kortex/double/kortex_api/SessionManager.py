from kortex_api import _device
from kortex_api.Exceptions.KServerException import KServerException

#: Kortex's answer to a login it refuses: ERROR_DEVICE (1), SESSION_NOT_IN_CREATION...
LOGIN_REFUSED = (1, 45)


class SessionManager:
    def __init__(self, router) -> None:
        self.router = router

    def CreateSession(self, create_session_info) -> None:
        device = _device.device()
        device.record("SessionManager.CreateSession")
        user, word = create_session_info.username, create_session_info.password
        if device.users.get(user) != word:
            raise KServerException("Login failed: wrong user name or password", *LOGIN_REFUSED)
        device.session = True

    def CloseSession(self, options=None) -> None:
        device = _device.device()
        device.record("SessionManager.CloseSession")
        device.session = False

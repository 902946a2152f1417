from kortex_api.autogen.messages._message import Message


class CreateSessionInfo(Message):
    FIELDS = {
        "username": "",
        "password": "",
        "session_inactivity_timeout": 0,
        "connection_inactivity_timeout": 0,
    }

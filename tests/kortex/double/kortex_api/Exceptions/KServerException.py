"""An error the arm answered with."""

from kortex_api.Exceptions.KException import KException


class KServerException(KException):
    def __init__(self, message: str, error_code: int, sub_code: int) -> None:
        super().__init__(message)
        self._code, self._sub = error_code, sub_code

    def get_error_code(self) -> int:
        return self._code

    def get_error_sub_code(self) -> int:
        return self._sub

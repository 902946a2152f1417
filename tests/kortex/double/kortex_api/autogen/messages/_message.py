"""Protobuf-like messages: declared fields only (a misspelt field raises, as protobuf does),
sub-messages made on first use, repeated fields with `add()`."""

from __future__ import annotations


class Repeated(list):
    def __init__(self, kind) -> None:
        super().__init__()
        self._kind = kind

    def add(self):
        item = self._kind()
        self.append(item)
        return item


class Message:
    #: field name -> default scalar, a Message subclass, or ("repeated", Message subclass)
    FIELDS: dict = {}

    def __init__(self, **values) -> None:
        for name, kind in self.FIELDS.items():
            if isinstance(kind, tuple):
                value = Repeated(kind[1])
            elif isinstance(kind, type) and issubclass(kind, Message):
                value = kind()
            else:
                value = kind
            object.__setattr__(self, name, value)
        for name, value in values.items():
            setattr(self, name, value)

    def __setattr__(self, name, value) -> None:
        if name not in self.FIELDS:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}")
        kind = self.FIELDS[name]
        if isinstance(kind, tuple) or (isinstance(kind, type) and issubclass(kind, Message)):
            raise AttributeError(f"assignment to {type(self).__name__}.{name} is not allowed")
        object.__setattr__(self, name, type(kind)(value))

    def __repr__(self) -> str:
        inside = ", ".join(f"{k}={getattr(self, k)!r}" for k in self.FIELDS)
        return f"{type(self).__name__}({inside})"


class Enum:
    def __init__(self, **values: int) -> None:
        self._values = values

    def Name(self, number: int) -> str:
        for name, value in self._values.items():
            if value == number:
                return name
        raise ValueError(f"unknown enum value {number}")

    def Value(self, name: str) -> int:
        return self._values[name]

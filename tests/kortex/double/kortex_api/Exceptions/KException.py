"""Kortex's base exception (raised by the double when the link is gone)."""


class KException(Exception):
    pass

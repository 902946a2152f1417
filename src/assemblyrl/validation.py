"""Checks for option values, shared by every stage's request: one line naming the option.

Each stage validates its own request (a frozen dataclass) with these before it starts work,
so a library caller gets the same errors as the command line.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from numbers import Integral, Real

from assemblyrl.errors import ConfigError

#: seeds are kept where every consumer (numpy, JSON readers, int64 columns) takes them
MAX_SEED = 2**63 - 1


def require_int(
    option: str, value: object, minimum: int | None = None, maximum: int | None = None
) -> int:
    """`value` as an int within [minimum, maximum]; ConfigError naming `option` otherwise."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ConfigError(f"{option} must be a whole number, got {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ConfigError(f"{option} must be at least {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ConfigError(f"{option} must be at most {maximum}, got {value}")
    return value


def require_seed(option: str, seed: object, count: int = 1) -> int:
    """A seed such that `seed`, ..., `seed + count - 1` are all valid seeds."""
    seed = require_int(option, seed, 0)
    if seed + count - 1 > MAX_SEED:
        raise ConfigError(
            f"{option} {seed} is too large: the seeds used go up to {seed + count - 1}, "
            f"past the largest supported seed {MAX_SEED} (2^63 - 1)"
        )
    return seed


def require_number(
    option: str,
    value: object,
    minimum: float | None = None,
    maximum: float | None = None,
    *,
    positive: bool = False,
) -> float:
    """`value` as a finite float (optionally > 0, within [minimum, maximum])."""
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ConfigError(f"{option} must be a finite number, got {value!r}")
    value = float(value)
    if positive and value <= 0:
        raise ConfigError(f"{option} must be positive, got {value:g}")
    if minimum is not None and value < minimum:
        raise ConfigError(f"{option} must be at least {minimum:g}, got {value:g}")
    if maximum is not None and value > maximum:
        raise ConfigError(f"{option} must be at most {maximum:g}, got {value:g}")
    return value


def require_choice(kind: str, value: object, known: Iterable[str]) -> str:
    """`value` if it is one of `known`; ConfigError listing the choices otherwise."""
    known = list(known)
    if value not in known:
        raise ConfigError(f"unknown {kind} {value!r}; choose one of: {', '.join(known)}")
    return value  # type: ignore[return-value]

"""One idiom for checking config fields: a check in each field's metadata, run in one loop.

A config dataclass declares each field with :func:`checked`, naming what the value must be::

    @dataclass(frozen=True)
    class Example:
        speed: float = checked(6.0, positive_finite)

and calls :func:`validate` in ``__post_init__``. A check returns None for a good value, or the
words that finish "``NAME`` must be ...", so every config reports a bad value the same way:
``speed must be a positive finite number, got -1``. Checks that tie several fields together
stay in the config's own ``__post_init__``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import MISSING, field, fields
from typing import Any

#: A check: None when the value is good, else what it must be.
Check = Callable[[Any], "str | None"]


def checked(default: Any = MISSING, check: Check | None = None, *,
            default_factory: Any = MISSING) -> Any:
    """A dataclass field whose value :func:`validate` checks with ``check``."""
    return field(default=default, default_factory=default_factory,
                 metadata={"check": check})


def validate(obj: Any, error: type[Exception] = ValueError, prefix: str = "") -> None:
    """Run every field's check; raise ``error`` naming the first bad field (``prefix`` goes
    before the name, for instance ``"reward "``)."""
    for f in fields(obj):
        check = f.metadata.get("check")
        if check is None:
            continue
        value = getattr(obj, f.name)
        need = check(value)
        if need is not None:
            raise error(f"{prefix}{f.name} must be {need}, got {value!r}")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def positive_int(v: Any) -> str | None:
    """An integer >= 1."""
    return None if _is_int(v) and v >= 1 else "a positive integer"


def nonnegative_int(v: Any) -> str | None:
    """An integer >= 0."""
    return None if _is_int(v) and v >= 0 else "an integer >= 0"


def fraction(v: Any) -> str | None:
    """A number in [0, 1]."""
    return None if _is_number(v) and 0 <= v <= 1 else "a number in [0, 1]"


def positive_number(v: Any) -> str | None:
    """A number > 0 (finite or not)."""
    return None if _is_number(v) and v > 0 else "a positive number"


def positive_finite(v: Any) -> str | None:
    """A finite number > 0."""
    return None if _is_number(v) and math.isfinite(v) and v > 0 else "a positive finite number"


def nonnegative_finite(v: Any) -> str | None:
    """A finite number >= 0."""
    return None if _is_number(v) and math.isfinite(v) and v >= 0 else "a finite number >= 0"


def finite(v: Any) -> str | None:
    """Any finite number."""
    return None if _is_number(v) and math.isfinite(v) else "a finite number"


def boolean(v: Any) -> str | None:
    """True or False (not 0 or 1)."""
    return None if isinstance(v, bool) else "true or false"


def mapping(v: Any) -> str | None:
    """A dict."""
    return None if isinstance(v, dict) else "a mapping of options"


def one_of(choices: Sequence[Any]) -> Check:
    """One of ``choices``."""
    listed = list(choices)

    def check(v: Any) -> str | None:
        return None if v in listed else f"one of {listed}"
    return check


def int_in(low: int, high: int, unit: str = "") -> Check:
    """An integer in ``low..high``."""
    def check(v: Any) -> str | None:
        return None if _is_int(v) and low <= v <= high else \
            f"an integer{' number of ' + unit if unit else ''} in {low}..{high}"
    return check


def number_in(low: float, high: float, unit: str = "") -> Check:
    """A number in ``low..high``."""
    def check(v: Any) -> str | None:
        return None if _is_number(v) and low <= v <= high else \
            f"within {low:g}..{high:g}{' ' + unit if unit else ''}"
    return check


def drop_retired(data: dict[str, Any], retired: dict[str, tuple[Any, str]]) -> dict[str, Any]:
    """``data`` without the retired fields set to the value that meant "off" (so saved configs
    load); a retired field set to anything else is refused, naming the version that removed
    it. ``retired`` maps each name to (off value, version)."""
    for key, (off, version) in retired.items():
        if key in data and data[key] == off:
            data = {k: v for k, v in data.items() if k != key}
        elif key in data:
            raise ValueError(f"{key} was removed in uavdqn {version} (measured no gain, see "
                             f"docs/research/README.md); drop it, it is set to {data[key]!r}")
    return data

"""Config-field checks that raise ``ValueError`` naming the field and its allowed range."""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Integral


def check_number(
    field: str,
    value: float,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``float(value)`` if it is finite and inside the interval, else raise ``ValueError``.

    ``low_open`` / ``high_open`` exclude the end points, e.g. ``check_number("dt", dt, 0, low_open=True)``
    accepts dt > 0.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be a number, got {value!r}") from None
    left = "(" if low_open else "["
    right = ")" if high_open else "]"
    allowed = f"{left}{'-inf' if low is None else low}, {'inf' if high is None else high}{right}"
    bad_low = low is not None and (x <= low if low_open else x < low)
    bad_high = high is not None and (x >= high if high_open else x > high)
    if not math.isfinite(x) or bad_low or bad_high:
        raise ValueError(f"{field} = {value!r} is outside the allowed range {allowed}")
    return x


def check_int(field: str, value: int, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` if it is an integer in [low, high], else raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, int | Integral):
        raise ValueError(f"{field} must be an integer, got {value!r}")
    check_number(field, value, low, high)
    return int(value)


def check_choice(field: str, value: str, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise ``ValueError`` listing them."""
    if value not in choices:
        raise ValueError(f"{field} = {value!r} is not one of {list(choices)}")
    return value


def check_names(field: str, value: Sequence[str], choices: Sequence[str] | None = None) -> tuple[str, ...]:
    """``value`` as a tuple if it is a non-empty list of names (each one of ``choices`` when given), else raise
    ``ValueError`` naming ``field`` (a number, a string, null, a nested list and an empty list are refused)."""
    if isinstance(value, str) or not isinstance(value, Sequence) or not value:
        listed = f" of {list(choices)}" if choices is not None else ""
        raise ValueError(f"{field} = {value!r} must be a non-empty list of names{listed}")
    for name in value:
        if not isinstance(name, str):
            raise ValueError(f"{field} = {list(value)!r} must list names, not {name!r}")
        if choices is not None:
            check_choice(field, name, choices)
    return tuple(value)


def check_text(field: str, value: str) -> str:
    """``value`` if it is a non-empty string (a folder, a name), else raise ``ValueError`` naming ``field``."""
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{field} = {value!r} must be a non-empty string")
    return value


def check_bool(field: str, value: bool) -> bool:
    """Return ``value`` if it is a bool, else raise ``ValueError`` (a string "false" is not false)."""
    if not isinstance(value, bool):
        raise ValueError(f"{field} must be true or false, got {value!r}")
    return value


def load_yaml(text: str):
    """YAML as configs read it: the safe loader with YAML 1.2's numbers, so that ``1e-9`` and ``9e-1`` are
    floats (YAML 1.1, PyYAML's default, reads exponents without a dot as strings)."""
    import re

    import yaml

    class Loader(yaml.SafeLoader):
        pass

    number = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$"
                        r"|^[-+]?\.(inf|Inf|INF)$|^\.(nan|NaN|NAN)$")
    tag = "tag:yaml.org,2002:float"
    Loader.add_implicit_resolver(tag, number, list("-+0123456789."))
    Loader.yaml_implicit_resolvers = {k: [(t, rx) for t, rx in v if t != tag or rx is number]
                                      for k, v in Loader.yaml_implicit_resolvers.items()}  # fmt: skip
    return yaml.load(text, Loader=Loader)  # noqa: S506 (a SafeLoader)


def coerce_numbers(config) -> None:
    """Replace a dataclass config's numeric fields given as numeric strings (a YAML or JSON quirk, or a caller's)
    by their numbers, in place; a field declared ``float`` takes an int as a float. Anything else is left
    for the field's own check, which names it."""
    import dataclasses

    for f in dataclasses.fields(config):
        if not f.init:
            continue
        value = getattr(config, f.name)
        kind = str(f.type).replace(" ", "")
        if isinstance(value, bool):
            continue
        if kind in ("float", "float|None") and isinstance(value, str | int) and not isinstance(value, bool):
            try:
                object.__setattr__(config, f.name, float(value))
            except ValueError:
                pass
        elif kind in ("int", "int|None") and isinstance(value, str):
            try:
                object.__setattr__(config, f.name, int(value))
            except ValueError:
                pass


def did_you_mean(name: str, choices) -> str:
    """" (did you mean 'x'?)" for the closest of ``choices`` to ``name``, or ""."""
    import difflib

    close = difflib.get_close_matches(str(name), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""

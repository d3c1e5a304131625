"""Command-line arguments checked like a scenario's fields: one line naming the option
and the bad value, before anything runs or any output is touched."""

from __future__ import annotations

import math

__all__ = ["ArgumentError", "positive", "non_negative", "at_most", "check_arguments"]


class ArgumentError(ValueError):
    """A bad command-line value (the message names the option and the value)."""


def positive(option: str, value, *, allow_none: bool = True):
    """``value`` if it is a finite number > 0 (or None, when allowed)."""
    if value is None and allow_none:
        return value
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ArgumentError(f"{option} = {value}: must be a finite number > 0")
    return value


def non_negative(option: str, value, *, allow_none: bool = True):
    """``value`` if it is a finite number >= 0 (or None, when allowed)."""
    if value is None and allow_none:
        return value
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise ArgumentError(f"{option} = {value}: must be a finite number >= 0")
    return value


def at_most(limit: float, why: str):
    """A test like :func:`positive` that also refuses values above ``limit``; the
    message gives the limit and ``why`` (its unit, and what holds the command to it)."""
    def test(option: str, value, *, allow_none: bool = True):
        positive(option, value, allow_none=allow_none)
        if value is not None and value > limit:
            raise ArgumentError(f"{option} = {value:g}: at most {limit:g} {why}")
        return value
    return test


def check_arguments(args, checks) -> None:
    """Apply ``checks``, pairs ``(attribute, test)`` with ``test`` one of
    :func:`positive` / :func:`non_negative`, to the parsed ``args`` (attributes
    missing from ``args`` are skipped; the option's name is ``--attribute-with-dashes``).
    Raises :class:`ArgumentError` at the first bad value."""
    for attribute, test in checks:
        if hasattr(args, attribute):
            test("--" + attribute.replace("_", "-"), getattr(args, attribute))

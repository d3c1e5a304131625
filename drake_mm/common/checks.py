"""Argument checks shared by the laws and the configuration (ValueError naming the argument and the value)."""

import math

import numpy as np


def finite_scalar(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real scalar, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return x


def finite_vector(name: str, value, dim: int | None = None) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real vector, got {value!r}") from None
    if v.ndim == 2 and 1 in v.shape:  # accept (m, 1) columns and (1, m) rows
        v = v.reshape(-1)
    if v.ndim != 1 or v.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D vector, got shape {v.shape}")
    if dim is not None and v.size != dim:
        raise ValueError(f"{name} must have {dim} components, got {v.size}: {v!r}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return v


def positive_diagonal(name, value, size, allow_zero=False):
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = np.full(size, float(a))
    elif a.ndim != 1 or a.shape[0] != size:
        raise ValueError(
            f"{name} must be a scalar or the 1-D diagonal of length {size}, "
            f"got shape {a.shape}: {value!r}"
        )
    bad = np.any(a < 0.0) if allow_zero else np.any(a <= 0.0)
    if not np.all(np.isfinite(a)) or bad:
        which = "non-negative" if allow_zero else "strictly positive"
        raise ValueError(f"{name} must be finite and {which}, got {value!r}")
    return a


def require_positive(config, names, where: str, *, allow_zero: bool = False) -> None:
    """Raise ValueError unless each field ``names`` of ``config`` is finite and > 0
    (>= 0 with ``allow_zero``); the message is ``"<where>.<name> = <value>: must be > 0"``.
    """
    for name in names:
        val = getattr(config, name)
        ok = np.isfinite(val) and (val >= 0 if allow_zero else val > 0)
        if not ok:
            raise ValueError(f"{where}.{name} = {val}: must be {'>=' if allow_zero else '>'} 0")


def require(condition, message, error: type[Exception] = ValueError) -> None:
    """Raise ``error(message)`` unless ``condition`` holds.

    The package's invariant checks: unlike ``assert`` they stay under ``python -O``.

    Parameters
    ----------
    condition : bool
        What must hold.
    message : object
        What the error says (``str()`` of it), naming the value that failed.
    error : type
        The exception raised, ``ValueError`` by default (``TypeError`` for a wrong type).
    """
    if not condition:
        raise error(str(message))


def value_text(value) -> str:
    """Compact text of a number or a (nested) list, as the error messages write them:
    ``[3, -2, 1.5]``, ``0.508``."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    try:
        x = float(value)
    except (TypeError, ValueError):
        return repr(value)
    return f"{x:.6g}"

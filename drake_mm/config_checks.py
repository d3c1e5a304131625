"""Checks shared by the configuration dataclasses (ValueError naming field and value)."""

import numpy as np


def require_positive(config, names, where: str, *, allow_zero: bool = False) -> None:
    """Raise ValueError unless each field ``names`` of ``config`` is finite and > 0
    (>= 0 with ``allow_zero``); the message is ``"<where>.<name> = <value>: must be > 0"``.
    """
    for name in names:
        val = getattr(config, name)
        ok = np.isfinite(val) and (val >= 0 if allow_zero else val > 0)
        if not ok:
            raise ValueError(f"{where}.{name} = {val}: must be {'>=' if allow_zero else '>'} 0")

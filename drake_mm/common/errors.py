"""The errors a run can stop with (its outputs' included), and the finite-value check of
the blocks' inputs."""

import numpy as np


class NonFiniteSignal(RuntimeError):
    """A NaN or inf reached a block's port."""


class Divergence(RuntimeError):
    """A state or an error went beyond its guard bound."""


class OutputError(RuntimeError):
    """An output folder or file that cannot be written; the message names the path."""


def check_finite(block: str, port: str, value, time: float) -> None:
    """Raise :class:`NonFiniteSignal` if ``value`` has a NaN or inf."""
    value = np.asarray(value)
    if not np.all(np.isfinite(value)):
        raise NonFiniteSignal(
            f"{block}: input port '{port}' = {np.array2string(value, precision=4)} is not "
            f"finite at t = {time:.3f} s")

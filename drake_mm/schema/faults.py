"""The faults injected into a run (``faults``): a payload put on and taken off the
platform, seeded noise on odometry and encoders.
"""

import dataclasses

import numpy as np

@dataclasses.dataclass
class PayloadFault:
    """A load put on the platform at ``on_time`` and taken off at ``off_time`` (ours).

    Attributes
    ----------
    mass : kg (0 = no payload).
    on_time, off_time : s; ``off_time`` <= ``on_time`` or beyond the run: it stays on.
    position : [x, y, z] of the load in the platform frame (m), a point mass.
    """

    mass: float = 0.0
    on_time: float = 0.0
    off_time: float = float("inf")
    position: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.30])


#: Largest noise seed (the sources are seeded with seed + 7919 k, k < 2, in 32 bits).
MAX_SEED = 2 ** 31 - 1


@dataclasses.dataclass
class SensorNoise:
    """Gaussian noise on odometry and encoders, seeded (ours).

    Attributes
    ----------
    q_sigma : (3 + na,) standard deviations on [x, y, psi, theta...] (m, rad); [] = none.
    v_sigma : (2 + na,) on [u, omega, theta_dot...] (m/s, rad/s); [] = none.
    period : s, a new sample every period (held in between).
    seed : seed of the noise, 0 .. :data:`MAX_SEED`.
    """

    q_sigma: list[float] = dataclasses.field(default_factory=list)
    v_sigma: list[float] = dataclasses.field(default_factory=list)
    period: float = 0.01
    seed: int = 0


@dataclasses.dataclass
class Faults:
    """Faults injected into a run."""

    payload: PayloadFault = dataclasses.field(default_factory=PayloadFault)
    noise: SensorNoise = dataclasses.field(default_factory=SensorNoise)

    def validate(self, nq: int, nv: int, where: str = "faults") -> None:
        p = self.payload
        if not (np.isfinite(p.mass) and p.mass >= 0):
            raise ValueError(f"{where}.payload.mass = {p.mass}: must be >= 0")
        if not (np.isfinite(p.on_time) and p.on_time >= 0):
            raise ValueError(f"{where}.payload.on_time = {p.on_time}: must be >= 0")
        if np.isnan(p.off_time):
            raise ValueError(f"{where}.payload.off_time = {p.off_time}: must be a time "
                             "(.inf: never taken off)")
        if len(p.position) != 3 or not np.all(np.isfinite(p.position)):
            raise ValueError(f"{where}.payload.position = {p.position}: need finite [x, y, z]")
        n = self.noise
        for name, size in (("q_sigma", nq), ("v_sigma", nv)):
            val = np.asarray(getattr(n, name), dtype=float)
            if len(val) and (val.shape != (size,) or not np.all(np.isfinite(val))
                             or np.any(val < 0)):
                raise ValueError(f"{where}.noise.{name} = {getattr(n, name)}: needs {size} "
                                 "finite values >= 0, or [] for none")
        if not (np.isfinite(n.period) and n.period > 0):
            raise ValueError(f"{where}.noise.period = {n.period}: must be > 0")
        if not 0 <= n.seed <= MAX_SEED:
            raise ValueError(f"{where}.noise.seed = {n.seed}: allowed 0 .. {MAX_SEED}")

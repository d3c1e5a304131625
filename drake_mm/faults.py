"""Faults the adaptation exists for: a payload changed mid-run and sensor noise.

(The other faults are scenario values: ``compensator.initial_error`` for 50 % / 70 %
parameter error, ``robot.lateral_grip`` for poorer grip, ``obstacles[i].appear_time``
for an obstacle that appears late.)
"""

import dataclasses

import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.primitives import Adder, Gain, RandomSource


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


@dataclasses.dataclass
class SensorNoise:
    """Gaussian noise on odometry and encoders, seeded (ours).

    Attributes
    ----------
    q_sigma : (3 + na,) standard deviations on [x, y, psi, theta...] (m, rad); [] = none.
    v_sigma : (2 + na,) on [u, omega, theta_dot...] (m/s, rad/s); [] = none.
    period : s, a new sample every period (held in between).
    seed : seed of the noise.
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


def payload_inertia(mass: float, position) -> SpatialInertia:
    """Spatial inertia of a point mass at ``position`` about the body origin."""
    return SpatialInertia(mass, np.asarray(position, dtype=float),
                          UnitInertia.PointMass(np.asarray(position, dtype=float)))


def payload_events(plant, platform_body, fault: PayloadFault, duration: float):
    """[(time, apply(root_context), description)] putting the load on and off."""
    if fault.mass <= 0:
        return []
    nominal = platform_body.default_spatial_inertia()
    loaded = nominal.Shift(np.zeros(3))
    loaded += payload_inertia(fault.mass, fault.position)

    def setter(inertia):
        def apply(root_context):
            ctx = plant.GetMyMutableContextFromRoot(root_context)
            platform_body.SetSpatialInertiaInBodyFrame(ctx, inertia)
        return apply

    events = [(fault.on_time, setter(loaded), f"payload +{fault.mass:g} kg on")]
    if fault.on_time < fault.off_time < duration:
        events.append((fault.off_time, setter(nominal), f"payload {fault.mass:g} kg off"))
    return events


def add_noise(builder, port, sigma, period: float, name: str):
    """port + sigma * N(0, 1) (C++ RandomSource, Gain, Adder); returns the noisy port."""
    sigma = np.asarray(sigma, dtype=float)
    source = builder.AddNamedSystem(
        f"{name}_noise_source",
        RandomSource(RandomDistribution.kGaussian, len(sigma), period))
    gain = builder.AddNamedSystem(f"{name}_noise_sigma", Gain(sigma))
    adder = builder.AddNamedSystem(f"{name}_noisy", Adder(2, len(sigma)))
    builder.Connect(source.get_output_port(), gain.get_input_port())
    builder.Connect(port, adder.get_input_port(0))
    builder.Connect(gain.get_output_port(), adder.get_input_port(1))
    return adder.get_output_port(), source


def seed_noise(sources, root_context, seed: int) -> None:
    """Seed each noise source (the same seed gives the same noise)."""
    for k, source in enumerate(sources):
        source.SetRandomContext(source.GetMyMutableContextFromRoot(root_context),
                                RandomGenerator(seed + 7919 * k))

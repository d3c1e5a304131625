"""Faults the adaptation exists for: a payload changed mid-run and sensor noise.

(The other faults are scenario values: ``compensator.initial_error`` for 50 % / 70 %
parameter error, ``robot.lateral_grip`` for poorer grip, ``obstacles[i].appear_time``
for an obstacle that appears late.)
"""


import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.primitives import Adder, Gain, RandomSource

from drake_mm.schema import PayloadFault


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

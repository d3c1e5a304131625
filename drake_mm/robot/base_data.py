"""The platform's speed limits from its model: the drive wheels' data.

A differential-drive base turning its wheels at most at omega_w (the wheel joints'
URDF velocity limit) with wheels of radius r goes at most u_max = omega_w r straight
ahead, and turns at most at 2 u_max / track on the spot (one wheel forward, the other
back; track the distance between the left and right wheels).  :func:`wheel_speed_limits`
reads r, the track and omega_w from the model: the wheels are the joints
:class:`~drake_mm.robot.model.ModelLayout` left free whose axis is across the platform
(y), with a finite velocity limit; r is the radius of the largest cylinder or sphere of
the wheel's link (any role), else the height of the wheel's axis above the platform's
origin (on the floor).
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["WheelLimits", "wheel_speed_limits"]


@dataclasses.dataclass(frozen=True)
class WheelLimits:
    """u_max (m/s), omega_max (rad/s) and where they came from."""

    u_max: float
    omega_max: float
    source: str


def _wheel_radius(kinematics, joint, X_PJ) -> float:
    from pydrake.geometry import Cylinder, Sphere

    inspector = kinematics.scene_graph.model_inspector()
    plant = kinematics.plant
    frame_id = plant.GetBodyFrameIdOrThrow(joint.child_body().index())
    radii = []
    for gid in inspector.GetGeometries(frame_id):
        shape = inspector.GetShape(gid)
        if isinstance(shape, (Cylinder, Sphere)):
            radii.append(float(shape.radius()))
    return max(radii) if radii else float(X_PJ.translation()[2])


def wheel_speed_limits(kinematics) -> WheelLimits | None:
    """The platform's :class:`WheelLimits` from its drive wheels, or None when the model
    has no pair of wheels across the platform with finite velocity limits."""
    layout = kinematics.layout
    if layout is None or not layout.wheels:
        return None
    plant = kinematics.plant
    context = plant.CreateDefaultContext()
    platform = kinematics.indices.platform_body.body_frame()
    found = []
    for name in layout.wheels:
        joint = plant.GetJointByName(name, kinematics.indices.model_instance)
        X_PJ = plant.CalcRelativeTransform(context, platform, joint.frame_on_parent())
        axis = X_PJ.rotation().matrix() @ np.asarray(joint.revolute_axis(), dtype=float)
        speed = float(joint.velocity_upper_limits()[0])
        if abs(abs(axis[1]) - 1.0) > 1e-6 or not np.isfinite(speed) or speed <= 0:
            continue
        found.append((name, speed, _wheel_radius(kinematics, joint, X_PJ),
                      float(X_PJ.translation()[1])))
    if not found:
        return None
    ys = [y for *_, y in found]
    track = max(ys) - min(ys)
    if not track > 0:
        return None
    u_max = min(speed * r for _, speed, r, _ in found)
    names = ", ".join(f"{n} {s:.4g} rad/s x r {r:.4g} m" for n, s, r, _ in found)
    return WheelLimits(u_max=u_max, omega_max=2 * u_max / track,
                       source=f"the wheels' limits ({names}; track {track:.4g} m)")

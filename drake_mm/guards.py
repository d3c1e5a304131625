"""Run-time guards: stop a run cleanly on NaN/inf or divergence, naming the cause.

A NaN in the plant's state aborts the whole process in C++ (Drake cannot rotate by
a NaN angle), which Python cannot catch.  Two guards stop the run before that:

- the Python blocks check their inputs and raise :class:`NonFiniteSignal` naming
  the block and the port (see :func:`check_finite`);
- a Simulator monitor checks the plant's state after every step: finite, and within
  the bounds of :class:`GuardConfig`; otherwise the simulator stops with a message.

The run's log up to that moment is still written (see :mod:`drake_mm.run`).
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import EventStatus


class NonFiniteSignal(RuntimeError):
    """A NaN or inf reached a block's port."""


class Divergence(RuntimeError):
    """A state or an error went beyond its guard bound."""


@dataclasses.dataclass
class GuardConfig:
    """Bounds beyond which a run is stopped as diverged (ours).

    Attributes
    ----------
    max_error : m, largest |h_tilde| allowed.
    max_platform_speed : m/s, largest |u| of the platform.
    max_yaw_rate : rad/s, largest |omega|.
    max_joint_speed : rad/s, largest arm joint rate.
    max_distance : m, largest distance of the platform from the world origin.
    """

    max_error: float = 3.0
    max_platform_speed: float = 3.0
    max_yaw_rate: float = 6.0
    max_joint_speed: float = 6.0
    max_distance: float = 1000.0

    def validate(self, where: str = "guards") -> None:
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{where}.{f.name} = {val}: must be > 0")


def check_finite(block: str, port: str, value, time: float) -> None:
    """Raise :class:`NonFiniteSignal` if ``value`` has a NaN or inf."""
    value = np.asarray(value)
    if not np.all(np.isfinite(value)):
        raise NonFiniteSignal(
            f"{block}: input port '{port}' = {np.array2string(value, precision=4)} is not "
            f"finite at t = {time:.3f} s")


def make_plant_monitor(plant, root_context, indices, guards: GuardConfig):
    """A Simulator monitor that stops the run on a non-finite or diverged plant state."""
    plant_context = plant.GetMyContextFromRoot(root_context)
    nq = plant.num_positions()
    i_x, i_y = int(indices.q_index[0]), int(indices.q_index[1])
    i_psi = int(indices.q_index[2])
    i_vx, i_vy = nq + int(indices.qd_index[0]), nq + int(indices.qd_index[1])
    i_w = nq + int(indices.qd_index[2])
    i_arm = nq + np.asarray(indices.qd_index[3:])
    names = ["x", "y", "psi"] + [j.name() for j in indices.arm_joints]

    def monitor(context):
        x = plant_context.get_discrete_state_vector().value()
        if not np.all(np.isfinite(x)):
            bad = np.nonzero(~np.isfinite(x))[0]
            return EventStatus.Failed(
                plant, f"the plant's state is not finite at t = {context.get_time():.3f} s "
                f"(state entries {bad.tolist()}); stopped before it reaches the solver")
        c, s = np.cos(x[i_psi]), np.sin(x[i_psi])
        u = c * x[i_vx] + s * x[i_vy]
        problems = []
        if abs(u) > guards.max_platform_speed:
            problems.append(f"|u| = {abs(u):.3g} m/s > guards.max_platform_speed = "
                            f"{guards.max_platform_speed}")
        if abs(x[i_w]) > guards.max_yaw_rate:
            problems.append(f"|omega| = {abs(x[i_w]):.3g} rad/s > guards.max_yaw_rate = "
                            f"{guards.max_yaw_rate}")
        if len(i_arm) and np.max(np.abs(x[i_arm])) > guards.max_joint_speed:
            k = int(np.argmax(np.abs(x[i_arm])))
            problems.append(f"|{names[3 + k]} rate| = {abs(x[i_arm][k]):.3g} rad/s > "
                            f"guards.max_joint_speed = {guards.max_joint_speed}")
        if np.hypot(x[i_x], x[i_y]) > guards.max_distance:
            problems.append(f"platform {np.hypot(x[i_x], x[i_y]):.3g} m from the origin > "
                            f"guards.max_distance = {guards.max_distance}")
        if problems:
            return EventStatus.Failed(
                plant, f"diverged at t = {context.get_time():.3f} s: " + "; ".join(problems))
        return EventStatus.Succeeded()

    return monitor


#: Signals checked, in the order they flow, when a run stopped on a NaN:
#: (system, output port).  None of them needs the kinematics of the plant.
DIAGNOSED = [
    ("kinematic_controller", "v_c"), ("kinematic_controller", "v_c_dot"),
    ("impedance_filter", "v_obs"), ("dynamic_compensator", "chi_hat"),
    ("mobile_manipulator", "v"), ("dynamic_compensator", "v_ref"),
]


def diagnose_nonfinite(station, context) -> str:
    """The first non-finite signal of the loop at ``context``, as 'block.port = value'.

    Used after Drake stopped a run on a NaN (e.g. "Detected NaN in applied generalized
    force input port"), to name the block it came from.  Returns "" if none is found.
    """
    plant = station.robot.plant
    x = plant.GetMyContextFromRoot(context).get_discrete_state_vector().value()
    if not np.all(np.isfinite(x)):
        return "mobile_manipulator plant state (non-finite entries " \
               f"{np.nonzero(~np.isfinite(x))[0].tolist()})"
    for sys_name, port in DIAGNOSED:
        system = station.systems[sys_name]
        try:
            value = system.GetOutputPort(port).Eval(system.GetMyContextFromRoot(context))
        except Exception:  # noqa: BLE001 - a diagnostic must not raise
            continue
        if not np.all(np.isfinite(value)):
            return f"{sys_name}.{port} = {np.array2string(np.asarray(value), precision=4)}"
    return ""

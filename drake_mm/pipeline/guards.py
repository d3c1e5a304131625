"""Run-time guards: stop a run cleanly on NaN/inf or divergence, naming the cause.

A NaN in the plant's state aborts the whole process in C++ (Drake cannot rotate by
a NaN angle), which Python cannot catch.  Two guards stop the run before that:

- the Python blocks check their inputs and raise :class:`NonFiniteSignal` naming
  the block and the port (see :func:`check_finite`);
- a :class:`Watchdog` block checks the plant's state every ``check_period``: finite,
  and within the bounds of :class:`GuardConfig`; otherwise the simulator stops with a
  message.  (A NaN force never reaches the state: Drake refuses it, and
  :func:`diagnose_nonfinite` names the block it came from.)

The run's log up to that moment is still written (see :mod:`drake_mm.pipeline.run`).
"""


import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_mm.common.errors import Divergence
from drake_mm.schema import GuardConfig
from drake_mm.common.checks import require


def plant_state_problem(x, layout, guards: GuardConfig, t: float):
    """A message if the plant state ``x`` is non-finite or beyond the guards, else None."""
    if not np.all(np.isfinite(x)):
        bad = np.nonzero(~np.isfinite(x))[0]
        return (f"the plant's state is not finite at t = {t:.3f} s (state entries "
                f"{bad.tolist()})")
    i_x, i_y, i_psi, i_vx, i_vy, i_w, i_arm, names = layout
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
        return f"diverged at t = {t:.3f} s: " + "; ".join(problems)
    return None


class Watchdog(LeafSystem):
    """Checks the plant's state every ``period`` and stops the run on trouble.

    Input ports
    -----------
    plant_state : the MultibodyPlant's state.

    A periodic publish event raises :class:`Divergence` (the Simulator stops with the
    message) when the state is non-finite or beyond :class:`GuardConfig`'s bounds.
    Drake itself refuses a NaN force before it reaches the plant's state.
    """

    def __init__(self, indices, nq_plant: int, nv_plant: int, guards: GuardConfig,
                 period: float):
        super().__init__()
        require(guards.check_period > 0, guards)
        self._guards = guards
        q, qd = indices.q_index, indices.qd_index
        self._layout = (int(q[0]), int(q[1]), int(q[2]), nq_plant + int(qd[0]),
                        nq_plant + int(qd[1]), nq_plant + int(qd[2]),
                        nq_plant + np.asarray(qd[3:]),
                        ["x", "y", "psi"] + [j.name() for j in indices.arm_joints])
        self._state = self.DeclareVectorInputPort("plant_state", nq_plant + nv_plant)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._Check)

    def _Check(self, context):
        problem = plant_state_problem(self._state.Eval(context), self._layout, self._guards,
                                      context.get_time())
        if problem is not None:
            # An exception stops AdvanceTo cleanly (a failed EventStatus from a Python
            # publish handler crashed pydrake 1.51 here).
            raise Divergence(f"{self.get_name()}: {problem}")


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
        system = station.system(sys_name)
        try:
            value = system.GetOutputPort(port).Eval(system.GetMyContextFromRoot(context))
        except Exception:  # noqa: BLE001 - a diagnostic must not raise
            continue
        if not np.all(np.isfinite(value)):
            return f"{sys_name}.{port} = {np.array2string(np.asarray(value), precision=4)}"
    return ""


def fastest_channel(station, context) -> str:
    """``"; fastest channel: joint NAME (|v| = ..., N x its limit L)"``: the velocity of v =
    [u, omega, theta_dot ...] furthest beyond its firmware limit at ``context`` (a
    diverging velocity loop shows there first), or "" if every one is within it."""
    from drake_mm.robot.sensors import encoder_velocities

    robot = station.robot
    plant, idx = robot.plant, robot.indices
    try:
        pc = plant.GetMyContextFromRoot(context)
        q, qd = plant.GetPositions(pc), plant.GetVelocities(pc)
        v = encoder_velocities(qd[idx.qd_index], q[idx.q_index][2])
        limits = station.resolved.firmware_limits
    except Exception:  # noqa: BLE001 - a diagnostic must not raise
        return ""
    if not np.all(np.isfinite(v)):
        return ""
    ratio = np.abs(v) / limits
    k = int(np.argmax(ratio))
    if ratio[k] <= 1.0:
        return ""
    names = ["u", "omega"] + [f"joint {j.name()}" for j in idx.arm_joints]
    unit = "m/s" if k == 0 else ("rad/s" if k == 1 else "")
    if k >= 2:
        from pydrake.multibody.tree import PrismaticJoint

        unit = "m/s" if isinstance(idx.arm_joints[k - 2], PrismaticJoint) else "rad/s"
    return (f"; fastest channel: {names[k]} (|v| = {abs(v[k]):.3g} {unit}, "
            f"{ratio[k]:.3g} x its limit {limits[k]:.3g})")

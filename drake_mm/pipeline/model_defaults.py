"""The defaults a scenario takes from its robot model.

The defaults of :class:`~drake_mm.schema.KinematicControllerParams`,
``Scenario.initial_q``, ``robot.firmware_limits`` and ``chi_true`` are the paper's and
the shipped 3-DOF robot's.  :func:`fill_model_defaults` re-derives, from the robot model,
the fields a scenario leaves at those defaults on a user's model or an arm of another
number of joints (theta_d, the per-joint gains, weights and limits, the start, the
firmware limits, chi_true); :func:`start_near_reference` is the start it gives a
tracking problem on a user's robot.  :func:`drake_mm.pipeline.validation.check_scenario`
fills them in before it checks a scenario; ``drake-mm init-robot``
(:mod:`drake_mm.pipeline.init_robot`) writes them into the paper's experiments.
"""

from __future__ import annotations

import numpy as np

from drake_mm.pipeline.scenario import ScenarioError
from drake_mm.robot.facts import is_shipped_model, wheel_speed_limits

__all__ = [
    "PAPER_JOINT_LIMIT",
    "START_OFFSET",
    "fill_model_defaults",
    "start_near_reference",
]

#: The paper's command limit of an arm joint (rad/s; section 5).
PAPER_JOINT_LIMIT = 1.5
#: Where h starts from h_d(0) in the tracking problems on a user's robot (m, to the
#: right; ours, as the shipped files: 0.1 m).
START_OFFSET = 0.1


def start_near_reference(sc, kin):
    """initial_q with the arm at ``controller.theta_d`` and the platform along x placed so
    that h starts :data:`START_OFFSET` m to the right of h_d(0) (the trajectory at t = 0,
    the path at its start); None for point stabilisation (h_d is the goal) or a reference
    that cannot be evaluated (its own checks report on it)."""
    from drake_mm.pipeline.curves import make_path, make_trajectory

    ref = sc.reference
    try:
        if ref.problem == "trajectory_tracking":
            h_d0 = np.asarray(make_trajectory(ref).value(0.0), dtype=float)
        elif ref.problem == "path_following":
            path = make_path(ref)
            h_d0 = np.asarray(path.point(float(path.s_min)), dtype=float)
        else:
            return None
    except (ValueError, ArithmeticError):
        return None
    theta = np.asarray(sc.controller.theta_d, dtype=float)
    if theta.shape != (kin.na,) or not np.all(np.isfinite(h_d0)):
        return None
    arm = kin.h(np.concatenate([[0.0, 0.0, 0.0], theta]))        # from the origin
    target = h_d0 + START_OFFSET * np.array([0.0, -1.0, 0.0])     # right of heading +x
    return [float(target[0] - arm[0]), float(target[1] - arm[1]), 0.0] + \
        [float(x) for x in theta]


def fill_model_defaults(sc, kin) -> dict:
    """Fill the values the model implies into the fields a scenario leaves at their
    defaults (in place); returns ``{field: where the value came from}`` of those filled.

    The defaults of :class:`~drake_mm.schema.KinematicControllerParams`,
    ``Scenario.initial_q``, ``robot.firmware_limits`` and ``chi_true`` are the paper's
    and the shipped 3-DOF robot's.  On a user's model (not ``package://drake_mm/``) or
    an arm of another number of joints, a field left at its default is re-derived:

    - ``controller.theta_d``: the model's manipulability optimum within the joint limits
      (:meth:`~drake_mm.robot.kinematics.MobileManipulatorKinematics.optimal_arm_configuration`);
    - ``initial_q``: the arm at theta_d, the platform at the origin (the shipped
      models; point stabilisation) or, on a user's model, placed so that h starts
      0.1 m to the right of h_d(0) (:func:`start_near_reference`);
    - ``k_v``, ``W``, ``D``, ``L_D``: the paper's platform entries and its per-joint
      value (1, 1, 0.02, 0.1) for every arm joint;
    - ``controller.limits``: the paper's platform limits (1 m/s, 2 rad/s) and per joint
      the smaller of the URDF's velocity limit and the paper's 1.5 rad/s;

    and on a user's model also

    - ``robot.firmware_limits``: from the drive wheels' velocity limits, radius and track
      (:func:`drake_mm.robot.facts.wheel_speed_limits`), where the model has them;
    - ``chi_true``: identified from the model with the arm at theta_d
      (:func:`drake_mm.robot.identification.identified_chi`, cached per model).

    A field the scenario gives is left as it is (and checked against the model's size).
    """
    from drake_mm.schema import IDENTIFIED_CHI, KinematicControllerParams, RobotConfig, Scenario

    na = kin.na
    default = KinematicControllerParams()
    own = not is_shipped_model(sc.robot.model_url)
    filled = {}
    if na == len(default.theta_d) and not own:
        return filled
    ctrl = sc.controller
    if list(ctrl.theta_d) == list(default.theta_d):
        ctrl.theta_d = [float(x) for x in kin.optimal_arm_configuration()[0]]
        filled["controller.theta_d"] = (f"the model's manipulability optimum "
                                        f"({kin.manipulability_measure()}) within the "
                                        "joint limits")
    if list(sc.initial_q) == list(Scenario().initial_q):
        start = start_near_reference(sc, kin) if own else None
        if start is None:
            sc.initial_q = [0.0, 0.0, 0.0] + list(ctrl.theta_d)
            filled["initial_q"] = "the platform at the origin, the arm at controller.theta_d"
        else:
            sc.initial_q = start
            filled["initial_q"] = (f"the arm at controller.theta_d, h {START_OFFSET:g} m to "
                                   "the right of h_d(0), the platform along x")
    if list(ctrl.k_v) == list(default.k_v):
        ctrl.k_v = [float(default.k_v[0])] * na
        filled["controller.k_v"] = "the paper's 1 for every joint"
    for name in ("W", "D", "L_D"):
        value = list(getattr(default, name))
        if list(getattr(ctrl, name)) == value:
            setattr(ctrl, name, value[:2] + [value[2]] * na)
            filled[f"controller.{name}"] = (f"the paper's platform entries, {value[2]:g} "
                                            "for every joint" if name != "W" else
                                            "1 for every channel (ours)")
    if list(ctrl.limits) == list(default.limits):
        urdf = kin.joint_velocity_limits()
        ctrl.limits = list(default.limits[:2]) + [
            float(min(PAPER_JOINT_LIMIT, v)) for v in urdf]
        filled["controller.limits"] = ("the paper's 1 m/s, 2 rad/s, per joint the smaller "
                                       "of the URDF's velocity limit and the paper's 1.5")
    if not own:
        return filled
    if list(sc.robot.firmware_limits) == list(RobotConfig().firmware_limits):
        wheels = wheel_speed_limits(kin)
        if wheels is not None:
            sc.robot.firmware_limits = [float(wheels.u_max), float(wheels.omega_max)]
            filled["robot.firmware_limits"] = wheels.source
    if list(sc.chi_true) == list(IDENTIFIED_CHI):
        from drake_mm.robot.identification import identified_chi

        try:
            sc.chi_true, where = identified_chi(sc.robot, kin, ctrl.theta_d)
        except ValueError as err:   # a robot section the build refuses: reported there
            raise ScenarioError(f"chi_true: cannot identify the model's ({err})") from err
        filled["chi_true"] = f"identified from the model (cached in {where})"
    return filled

"""The adaptive dynamic compensator (paper eqs. 26-30, Fig. 7).

v_ref = Phi(q, v, sigma) chi_hat with sigma = v_c_dot + L_v tanh(L_v^-1 K_v v_tilde),
v_tilde = v_c - v, and the robust update law with sigma-modification
chi_hat_dot = gamma^-1 Phi^T H v_tilde - gamma^-1 Gamma chi_hat; chi_hat is the
block's continuous state.  As in the paper's experiments only the platform is
compensated: the arm channels of v_ref are v_c itself.

Additions of ours (:mod:`drake_mm.control.laws.compensation`'s docstring names the
modules of the laws):

- given the robot's firmware limits (``limits``) and ``compensator.anti_windup`` (the
  default), v_ref saturates at them and the adaptation is frozen on a saturated
  platform channel; the unsaturated demand is the output ``v_ref_demand`` (what the
  limit events count, :mod:`drake_mm.pipeline.limit_events`);
- with ``compensator.bound.physical`` (the default), chi_hat is projected onto the set
  the model allows, whose signs of theta_3 and theta_5 are those of ``b``, the distance
  of the centre of mass ahead of the wheel axle (:func:`platform_com_offset`);
- with ``compensator.composite.enabled`` (off by default), the prediction-error term of
  composite adaptation is added to eq. (30); with ``composite.gain: least_squares`` the
  least-squares gain ``P(t)`` takes the place of ``gamma^-1``.

The block is described once (:func:`dynamic_compensator_block`, calling the laws of
:mod:`drake_mm.control.laws.compensation`) and built as a LeafSystem or as C++
SymbolicVectorSystems from the same functions (:mod:`drake_mm.common.law_blocks`).
With composite adaptation the terms its rates share (the estimate, the regressor, the
demand Phi chi_hat, the rate before and after the least-squares gain) are stages
(:class:`~drake_mm.common.law_blocks.Stage`), each evaluated once per evaluation of the
block instead of once per occurrence in the projected rate's expressions.
:func:`robot_terms` gives the robot's ``limits`` and ``b`` from its model.

Input ports
-----------
v_c : (2 + na,) kinematic controller command.
v_c_dot : (2 + na,) its rate (from the kinematic controller's own samples).
v : (2 + na,) measured velocities [u, omega, theta_dot...].
q : (3 + na,) configuration (the platform regressor does not use it; kept so an
    arm model's regressor can).

Output ports
------------
v_ref : (2 + na,) the velocity references sent to the robot (within ``limits``).
chi_hat : (6,) the current parameter estimate.
v_ref_demand : (2 + na,) v_ref before the saturation (equal to v_ref within the limits,
    and always without limits or anti-windup).

State
-----
Continuous chi_hat (6,), constant in the "fixed" and "none" modes; with
``compensator.composite.enabled`` (ours) followed by the six prediction-error filters
(:func:`~drake_mm.control.laws.composite_adaptation.prediction_filter_derivative`,
zero at the start: the robot at rest), and with ``composite.gain: least_squares`` by
the gain's 12 states (:func:`~drake_mm.control.laws.least_squares_gain.gain_matrix`,
``gamma^-1`` at the start).  The update law is projected onto :meth:`~drake_mm.schema.AdaptationBound.projection_box` (the physical
set, and with ``bound.mode: projection`` the box around chi_hat(0) too); the output
chi_hat is the state clipped to that box (equal to it but for an integration step past
a face, which the state then returns from:
:data:`~drake_mm.control.laws.adaptation_bounds.RETURN_TIME`).
"""

import numpy as np

from drake_mm.common.law_blocks import LawBlock, Output, Stage, build_block
from drake_mm.control.laws.compensation import PlatformCompensationLaw
from drake_mm.control.laws.composite_adaptation import N_PREDICTION_FILTERS
from drake_mm.control.laws.platform_model import N_CHI_PLATFORM
from drake_mm.robot.subsystem import robot_velocity_limits
from drake_mm.schema import CompensatorParams


def platform_com_offset(kinematics, theta) -> float:
    """b: m, how far the robot's centre of mass lies ahead of the wheel axle.

    The x coordinate, in the platform's frame, of the whole model's centre of mass
    with the arm at ``theta``; the platform frame's origin is its reference point, the
    point the lateral tyre grip holds (the axle of the unicycle model, eq. 1).

    Parameters
    ----------
    kinematics : :class:`~drake_mm.robot.kinematics.MobileManipulatorKinematics`.
    theta : (na,) arm joint angles (e.g. the controller's theta_d).
    """
    q = np.zeros(kinematics.nq)
    q[3:] = np.asarray(theta, dtype=float)  # platform at the origin, heading along x
    plant = kinematics.plant
    context = plant.CreateDefaultContext()
    full = plant.GetPositions(context).copy()
    full[kinematics.indices.q_index] = q
    plant.SetPositions(context, full)
    p_WCm = plant.CalcCenterOfMassPositionInWorld(context)
    X_WP = plant.EvalBodyPoseInWorld(context, kinematics.indices.platform_body)
    return float((X_WP.inverse() @ p_WCm)[0])


def robot_terms(robot_config, kinematics, theta) -> dict:
    """The compensator's robot-dependent arguments: ``{"limits": the firmware limits of
    v_ref (robot_velocity_limits), "b": platform_com_offset(kinematics, theta)}``."""
    return {"limits": robot_velocity_limits(robot_config, kinematics),
            "b": platform_com_offset(kinematics, theta)}


def dynamic_compensator_block(params: CompensatorParams, chi_hat0, na: int, *,
                              limits=None, b=None) -> LawBlock:
    """The ports and laws of the compensator (eqs. 26-30) for a robot with na arm joints.

    ``limits`` : None or (2 + na,) the firmware limits of v_ref (saturation and
    anti-windup when ``params.anti_windup``); ``b`` : m, needed when
    ``params.bound.physical`` (:func:`robot_terms` gives both).
    """
    nv = 2 + na
    chi_hat0 = np.asarray(chi_hat0, dtype=float)
    if params.bound.physical and b is None:
        raise ValueError("compensator.bound.physical needs b, the robot's centre of mass "
                         "ahead of the wheel axle (robot_terms), or bound.physical: false")
    box = params.bound.projection_box(chi_hat0, b)
    if limits is not None:
        limits = np.asarray(limits, dtype=float)
    composite = params.composite.enabled
    law = PlatformCompensationLaw(
        params.H, params.K_v, params.L_v, params.gamma, params.Gamma, box=box,
        limits=limits if params.anti_windup else None,
        prediction=(params.composite.K_e, params.composite.tau) if composite else None,
        dead_zone=params.dead_zone,
        least_squares=(params.composite.forgetting
                       if composite and params.composite.gain == "least_squares" else None))
    if composite and params.mode == "adaptive":
        return _staged_block(law, nv, na, _initial_state(law, chi_hat0, composite))
    n_chi = N_CHI_PLATFORM

    # The state x[:6] is chi_hat but for a discrete step past a face of the box: the
    # estimate is it clipped to the box (law.estimate; x[:6] itself without a box).
    # With composite adaptation (constant here: "fixed" or "none") x[6:] are the
    # prediction-error filters.
    def demand(x, v_c, v_c_dot, v):
        if params.mode == "none":
            return v_c
        Phi, _ = law.regressor(v_c, v_c_dot, v)                               # eqs. 26, 28
        return np.concatenate([law.v_ref_platform(Phi, law.estimate(x[:n_chi])),
                               v_c[2:]])                                       # eq. 29

    def v_ref(x, v_c, v_c_dot, v):
        return law.saturate(demand(x, v_c, v_c_dot, v))             # the limits (ours)

    def dynamics(x, v_c, v_c_dot, v, q):
        if params.mode != "adaptive":
            return np.zeros(len(x))
        chi = x[:n_chi]
        Phi, v_tilde = law.regressor(v_c, v_c_dot, v)
        v_demand = law.v_ref_platform(Phi, law.estimate(chi))
        # eq. 30, frozen on the saturated channels, projected (both ours)
        return law.chi_hat_dot(Phi, v_tilde, chi, v_demand)

    reads = ("v_c", "v_c_dot", "v")
    return LawBlock(
        name="dynamic_compensator",
        inputs={"v_c": nv, "v_c_dot": nv, "v": nv, "q": 3 + na},
        outputs={"v_ref": Output(nv, v_ref, reads),
                 "chi_hat": Output(N_CHI_PLATFORM, lambda x: law.estimate(x[:n_chi])),
                 "v_ref_demand": Output(nv, demand, reads)},
        initial_state=_initial_state(law, chi_hat0, composite), dynamics=dynamics)


def _staged_block(law, nv, na, initial_state) -> LawBlock:
    """The adaptive compensator with composite adaptation, its shared terms as stages.

    The same laws as :func:`dynamic_compensator_block`'s ``dynamics`` and outputs,
    evaluated in the same order; the estimate, the regressor with v_tilde and the demand
    Phi chi_hat, and the rate before and after the least-squares gain are each computed
    once (:class:`~drake_mm.common.law_blocks.Stage`) instead of once per occurrence in
    the projected rate's expression trees.
    """
    n_chi = N_CHI_PLATFORM
    n_z = n_chi + N_PREDICTION_FILTERS
    n_phi = 2 * n_chi

    def estimate(x):
        return law.estimate(x[:n_chi])

    def regressor(x, v_c, v_c_dot, v, chi):                 # eqs. 26, 28, 29: Phi, v~, demand
        Phi, v_tilde = law.regressor(v_c, v_c_dot, v)
        return np.concatenate([Phi.reshape(-1), v_tilde, law.v_ref_platform(Phi, chi)])

    def Phi_of(regressor):
        return regressor[:n_phi].reshape(2, n_chi)

    def gain(x):
        return None if law.least_squares is None else law.gain(x[n_z:])

    def v_demand_of(regressor):
        return regressor[n_phi + 2:]

    def unweighted(x, v, chi, regressor):
        extra = law.prediction_term(x[n_chi:n_z], v, chi)              # composite (ours)
        return law.unweighted_rate(Phi_of(regressor), regressor[n_phi:n_phi + 2], chi,
                                   v_demand_of(regressor), extra)       # eq. 30 (+ ours)

    def sent(v_c, v_demand):
        return law.saturate(np.concatenate([v_demand, v_c[2:]]))     # the limits (ours)

    def dynamics(x, v_c, v, chi, regressor, rate, **_):  # the other signals: unread
        z = x[n_chi:n_z]
        parts = [law.projected(rate, chi, x[:n_chi], gain(x)),
                 law.filter_dot(z, v, sent(v_c, v_demand_of(regressor)))]
        if law.least_squares is not None:                           # least squares (ours)
            parts.append(law.gain_dot(x[n_z:], z, v))
        return np.concatenate(parts)

    return LawBlock(
        name="dynamic_compensator",
        inputs={"v_c": nv, "v_c_dot": nv, "v": nv, "q": 3 + na},
        stages={
            "chi": Stage(n_chi, estimate),
            "regressor": Stage(n_phi + 4, regressor, ("v_c", "v_c_dot", "v", "chi")),
            "unweighted_rate": Stage(n_chi, unweighted, ("v", "chi", "regressor")),
            "rate": Stage(n_chi, lambda x, unweighted_rate: law.weighted(unweighted_rate,
                                                                         gain(x)),
                          ("unweighted_rate",)),
        },
        outputs={"v_ref": Output(nv, lambda x, v_c, regressor: sent(
                     v_c, v_demand_of(regressor)), ("v_c", "regressor")),
                 "chi_hat": Output(N_CHI_PLATFORM, estimate),
                 "v_ref_demand": Output(nv, lambda x, v_c, regressor: np.concatenate(
                     [v_demand_of(regressor), v_c[2:]]), ("v_c", "regressor"))},
        initial_state=initial_state, dynamics=dynamics)


def _initial_state(law, chi_hat0, composite):
    """chi_hat(0); with composite adaptation the filters at zero (the robot at rest);
    with the least-squares gain its states at ``gamma^-1``."""
    if not composite:
        return chi_hat0
    parts = [chi_hat0, np.zeros(N_PREDICTION_FILTERS)]
    if law.least_squares is not None:
        parts.append(law.initial_gain())
    return np.concatenate(parts)


def make_dynamic_compensator(params: CompensatorParams, chi_hat0, na: int,
                             implementation: str = "symbolic", *, limits=None, b=None):
    """The compensator as a system named ``dynamic_compensator`` (see the module docstring).

    ``implementation``: "symbolic" (C++ SymbolicVectorSystem) or "python" (LeafSystem);
    ``limits``, ``b``: as :func:`dynamic_compensator_block`.
    """
    return build_block(dynamic_compensator_block(params, chi_hat0, na, limits=limits, b=b),
                       implementation)

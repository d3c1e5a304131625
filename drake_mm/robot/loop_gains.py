"""The low-level loops' gains, and their stability over the arm's whole workspace.

The loops' forces are applied to the discrete plant explicitly: over one plant step h a
joint-rate loop of gain kp on a joint of effective inertia m (1 / (M^-1)_ii, the arm and
the platform moving under it) multiplies the rate error by 1 - kp h / m, which diverges
past kp h / m = 2.  For the arms together the condition is on the largest eigenvalue:
h lambda_max(M^-1 K) < 2 (M^-1's arm block, K = diag(kp)).

The arm's loops are designed for the time constant ``robot.tau_arm`` at theta_d
(kp_i = M_ii(theta_d) / tau_arm), as a servo tuned at its working posture.  An arm's
effective inertia can be far smaller elsewhere (a roll joint with the arm straight has
only its own link to turn: 53 x less than with the elbow bent on the test robot), so
each gain is bounded by what is stable at every configuration of the workspace
(:func:`workspace_inverse_inertia`: theta_d, the zero posture and a Halton set of
:data:`WORKSPACE_SAMPLES` configurations inside the joint limits):

    kp_i <= c / (h max_q (M^-1)_ii(q)),

with the largest c that keeps h lambda_max(M^-1 K) <= STABLE_FRACTION < 2 everywhere
sampled (:func:`stable_arm_gains`).  A bounded joint is slower at theta_d than tau_arm; the run's notes say which
(:attr:`ArmLoopReport.notes`).  :func:`check_loop_stability` is the explicit-step
condition itself, evaluated at build time on the same configurations (ours: the
fraction and the sample count).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_mm.robot.low_level_loops import LowLevelGains

__all__ = ["STABLE_FRACTION", "WORKSPACE_SAMPLES", "ArmLoopReport", "workspace_configurations",
           "workspace_inverse_inertia", "compute_low_level_gains", "check_loop_stability",
           "arm_loop_report"]

#: Bound on h trace(M^-1 K) of the arm loops over the workspace (ours: half of the
#: explicit-step limit 2, room for the integral action and the platform's motion).
STABLE_FRACTION = 1.0
#: Configurations of the arm's workspace sampled (ours), besides theta_d and zero.
WORKSPACE_SAMPLES = 256


def workspace_configurations(kinematics, theta_d=None) -> np.ndarray:
    """Arm configurations (K, na): ``theta_d``, the zero posture (inside the limits) and
    a Halton set over the joint limits (a continuous joint over [-pi, pi])."""
    from scipy.stats import qmc

    lo, hi = kinematics.joint_limits()
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    rows = [np.clip(np.zeros(kinematics.na), lo, hi)]
    if theta_d is not None:
        rows.append(np.asarray(theta_d, dtype=float))
    if kinematics.na:
        unit = qmc.Halton(d=kinematics.na, scramble=False).random(WORKSPACE_SAMPLES + 1)[1:]
        rows.extend(lo + unit * (hi - lo))
    return np.array(rows)


def _mass_matrix(plant, context, indices, theta):
    q = plant.GetPositions(context).copy()
    q[indices.q_index[3:]] = theta
    plant.SetPositions(context, q)
    return plant.CalcMassMatrix(context)


def workspace_inverse_inertia(kinematics, theta_d=None):
    """(configurations, blocks): the arm block of M(q)^-1 (the whole plant's inverse mass
    matrix, so the platform moves under the arm) at each of
    :func:`workspace_configurations`, shape (K, na, na).  Kept on ``kinematics``."""
    key = None if theta_d is None else tuple(float(x) for x in theta_d)
    cache = kinematics.__dict__.setdefault("_workspace_inverse_inertia", {})
    if key not in cache:
        plant, idx = kinematics.plant, kinematics.indices
        context = plant.CreateDefaultContext()
        arm = np.asarray(idx.qd_index[3:])
        configs = workspace_configurations(kinematics, theta_d)
        blocks = np.array([np.linalg.inv(_mass_matrix(plant, context, idx, th))[np.ix_(arm, arm)]
                           for th in configs])
        cache[key] = (configs, blocks)
    return cache[key]


def compute_low_level_gains(plant, plant_context, indices, config, q_nominal=None, *,
                            inverse_inertia=None) -> LowLevelGains:
    """PI gains giving each loop the configured time constant on this model.

    The platform loops cancel the viscous pole (ki = kp * b / m), which makes the
    closed loop u_ref -> u exactly first order with time constant tau_u on a
    straight run; the arm loops use the joint's inertia (reflected rotor inertia
    included) at ``q_nominal`` from the plant's mass matrix, each bounded by the
    workspace's stability bound (module docstring) when ``inverse_inertia`` (the
    blocks of :func:`workspace_inverse_inertia`) is given.
    """
    q_full = plant.GetPositions(plant_context).copy()
    if q_nominal is not None:
        q_full[indices.q_index] = q_nominal
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q_full)
    M = plant.CalcMassMatrix(ctx)
    qd = indices.qd_index
    mass = M[qd[0], qd[0]]
    izz = M[qd[2], qd[2]]
    arm_inertia = np.array([M[i, i] for i in qd[3:]])
    kp_arm = arm_inertia / config.tau_arm
    if inverse_inertia is not None and len(kp_arm):
        kp_arm = stable_arm_gains(kp_arm, inverse_inertia, config.time_step)
    kp = np.concatenate(([mass / config.tau_u, izz / config.tau_omega], kp_arm))
    ki = np.concatenate(([config.rolling_resistance / config.tau_u,
                          config.yaw_friction / config.tau_omega],
                         kp[2:] / config.arm_integral_time))
    lateral = config.lateral_grip * mass / config.time_step
    return LowLevelGains(kp=kp, ki=ki, lateral_damping=lateral)


def _largest_step_gain(kp, blocks, time_step) -> float:
    """max over the blocks of h lambda_max(M^-1 K) (via the symmetric K^1/2 M^-1 K^1/2)."""
    root = np.sqrt(kp)
    sym = root[None, :, None] * blocks * root[None, None, :]
    return time_step * float(np.max(np.linalg.eigvalsh((sym + np.swapaxes(sym, 1, 2)) / 2)))


def stable_arm_gains(design, inverse_inertia, time_step: float) -> np.ndarray:
    """The arm gains: ``design`` where that is stable with margin, else bounded.

    Each joint's gain is at most c / (h max_q (M^-1)_ii(q)) (alone, the joint's loop
    would have the step gain c at its lightest configuration), with the largest
    c <= STABLE_FRACTION (found by bisection) that keeps h lambda_max(M^-1 K) <=
    STABLE_FRACTION at every sampled configuration.
    """
    design = np.asarray(design, dtype=float)
    blocks = np.asarray(inverse_inertia)
    worst = np.max(np.diagonal(blocks, axis1=1, axis2=2), axis=0)

    def gains(c):
        return np.minimum(design, c / (time_step * worst))

    if _largest_step_gain(gains(STABLE_FRACTION), blocks, time_step) <= STABLE_FRACTION:
        return gains(STABLE_FRACTION)
    lo, hi = 0.0, STABLE_FRACTION       # lambda_max(M^-1 K) <= trace: c = 1/na is stable
    for _ in range(40):
        mid = (lo + hi) / 2
        if _largest_step_gain(gains(mid), blocks, time_step) <= STABLE_FRACTION:
            lo = mid
        else:
            hi = mid
    return gains(lo)


def check_loop_stability(gains: LowLevelGains, inverse_inertia, configurations,
                         time_step: float, joint_names, where: str = "robot.tau_arm",
                         tau_arm: float | None = None):
    """The explicit-step condition h lambda_max(M^-1 K) < 2 of the arm loops at every
    sampled configuration; returns the largest value.

    Raises
    ------
    ValueError
        Naming the joint that dominates the unstable mode, the configuration and the
        value, if the condition fails anywhere.
    """
    kp = np.asarray(gains.kp[2:], dtype=float)
    if not len(kp):
        return 0.0
    root = np.sqrt(kp)
    worst, worst_k, worst_vec = 0.0, 0, None
    for k, block in enumerate(np.asarray(inverse_inertia)):
        sym = root[:, None] * block * root[None, :]            # similar to M^-1 K
        values, vectors = np.linalg.eigh((sym + sym.T) / 2)
        lam = time_step * float(values[-1])
        if lam > worst:
            worst, worst_k, worst_vec = lam, k, vectors[:, -1] / root
    if worst >= 2.0:
        j = int(np.argmax(np.abs(worst_vec)))
        theta = np.asarray(configurations[worst_k])
        raise ValueError(
            f"{where}: the arm's velocity loops would diverge: at theta = "
            f"{np.array2string(theta, precision=3)} the explicit-step gain h lambda_max("
            f"M^-1 K) is {worst:.3g} (stable below 2), mostly on joint "
            f"{joint_names[j]!r} (kp = {kp[j]:.4g}); raise {where}"
            + (f" above {tau_arm * worst / 2:.3g} s" if tau_arm else ""))
    return worst


@dataclasses.dataclass(frozen=True)
class ArmLoopReport:
    """The arm loops' design: per joint the gain, the time constant at theta_d and
    whether the workspace bound set the gain; the largest explicit-step gain.

    Attributes
    ----------
    joints : joint names.
    kp : the arm gains.
    time_constants : s, M_ii(theta_d) / kp_i.
    bounded : per joint, True where the workspace's bound is below M_ii(theta_d)/tau_arm.
    explicit_step_gain : max over the workspace of h lambda_max(M^-1 K) (stable < 2).
    samples : configurations it was evaluated at.
    """

    joints: tuple
    kp: tuple
    time_constants: tuple
    bounded: tuple
    explicit_step_gain: float
    samples: int

    def notes(self) -> list:
        """One line if a gain was bounded by the workspace, else none."""
        slow = [f"{name} (time constant {tau:.3g} s at theta_d)"
                for name, tau, b in zip(self.joints, self.time_constants, self.bounded) if b]
        if not slow:
            return []
        return ["arm loop gains bounded for stability over the workspace (h lambda_max("
                f"M^-1 K) <= {self.explicit_step_gain:.3g} over {self.samples} "
                "configurations): " + ", ".join(slow)]

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def arm_loop_report(kinematics, config, theta_d) -> tuple:
    """(gains, report): the loops' gains of ``config`` on ``kinematics``' model tuned at
    ``theta_d`` and bounded over the workspace, with the build-time stability check
    (:func:`check_loop_stability`, ValueError on failure) and an :class:`ArmLoopReport`."""
    plant, idx = kinematics.plant, kinematics.indices
    q_nominal = np.zeros(idx.nq)
    q_nominal[3:] = theta_d
    configs, blocks = workspace_inverse_inertia(kinematics, theta_d)
    gains = compute_low_level_gains(plant, plant.CreateDefaultContext(), idx, config,
                                    q_nominal, inverse_inertia=blocks)
    names = tuple(j.name() for j in idx.arm_joints)
    worst = check_loop_stability(gains, blocks, configs, config.time_step, names,
                                 tau_arm=config.tau_arm)
    context = plant.CreateDefaultContext()
    M = _mass_matrix(plant, context, idx, theta_d)
    inertia = np.array([M[i, i] for i in idx.qd_index[3:]])
    kp = np.asarray(gains.kp[2:])
    design = inertia / config.tau_arm
    report = ArmLoopReport(joints=names, kp=tuple(float(k) for k in kp),
                           time_constants=tuple(float(t) for t in inertia / kp),
                           bounded=tuple(bool(b) for b in kp < design * (1 - 1e-12)),
                           explicit_step_gain=float(worst), samples=len(configs))
    return gains, report

"""Peer benchmark: the paper's trajectory tracking on drake_mm and on MuJoCo + numpy.

One process, one run.  Both sides simulate the same closed loop for the same time
(default 60 s) and the wall time of each is the median of ``--repeats`` repetitions,
interleaved (ours, MuJoCo, ours, MuJoCo ...) because the machine is shared and noisy;
the ratio ours / MuJoCo is the median of the ratios of the repetitions run side by side.

(1) ours: ``trajectory_tracking.yaml`` through :func:`drake_mm.pipeline.run.prepare_run`
    and :func:`~drake_mm.pipeline.run.simulate` (figures and Meshcat off).  Wall time of
    ``simulate`` (the build is not timed).  Its safety layer is on, as shipped, and
    corrects no sample here (no obstacle): the peer has none, the runs still agree, and
    the layer's cost stays on our side.
(2) the peer: the same loop written directly on MuJoCo with numpy, as a user might:

    - the same robot: the project's URDF read by MuJoCo, saved as MJCF
      (``mj_saveLastXML``), then slide-x, slide-y and hinge-z joints added at the
      platform's root with the model's viscous base damping, the reflected rotor inertia
      (``drake:rotor_inertia * drake:gear_ratio**2``) as each arm joint's ``armature``,
      a site at the end effector, the plant step as ``timestep``, the Euler integrator
      (implicit in the joint damping, as SAP is) and contacts disabled (the platform
      moves on planar joints: there is no floor to touch; gravity stays on, it acts on
      the arm only since the base has no vertical degree of freedom).  Before the runs
      h, J, the mass matrix and the gravity torque are compared with Drake's at a few
      configurations (printed);
    - every plant step (1 ms), in Python: the adaptive compensator as the scenario has it
      (:class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw`, eqs. 26-30,
      and the shipped file's additions of ours: the saturation at the firmware limits
      with the adaptation frozen there, composite adaptation with its least-squares gain,
      the projection onto the physical set; its 24 states by explicit Euler, in the
      order of the loop's block), the firmware's clamp of v_ref, the low-level PI loops
      and the tyre grip (a lateral damping force) with the robot's gains
      (:func:`drake_mm.robot.subsystem.compute_low_level_gains`; written in numpy, checked
      against the loop's law :func:`drake_mm.robot.low_level_loops.low_level_generalized_forces`
      at random inputs; PI integrals by explicit Euler), the arm's gravity feed-forward
      (MuJoCo's ``mj_rne`` at zero velocity) as ``qfrc_applied``, then ``mj_step2`` and
      ``mj_step1``;
    - every controller period (the scenario's, 5 ms): eq. (8)
      (:class:`~drake_mm.control.laws.kinematic_control.KinematicControlLaw`
      and :class:`~drake_mm.control.laws.kinematic_control.SecondaryTask` with the
      scenario's gains), h from the end-effector site and J = ``mj_jacSite`` T(q) (w.r.t.
      v = [u, omega, theta_dot]), the reference from
      :func:`drake_mm.pipeline.curves.make_trajectory`; and v_c_dot as the loop's
      controller has it ("exact"): eq. (8) differentiated along the ideal motion by the
      law's own rate, J_dot from ``mj_jacDot`` on a second MjData.

    The order of the updates within a step is the one Drake's simulator follows in our
    run: the plant's forces from the state x_n at the start of the step; the controller's
    sample at t_n from the state after the plant's update (x_{n+1}: ours samples
    SAMPLE_OFFSET = 1 ns after the plant's step, drake_mm.common.timing); the continuous
    states (PI integrals, chi_hat) integrated over the step with the derivatives at
    x_{n+1} and the new command.  The two runs then agree sample by sample (printed; to
    about 1e-10 m: ours integrates the first nanosecond after a sample with the previous
    command).

Printed: wall time and real-time factor of each, the ratio, the RMS of ||h_tilde|| over
the second half of each run (they must agree within 0.5 mm; the exit status is 1 if they
do not), the largest difference of h between the runs, and, from one more instrumented
MuJoCo run, the cost of one MuJoCo step and of one eq. (8) sample (with its rate) in the
loop; then one such sample outside the loop on both sides (h, J and J_dot from the
functions generated from the symbolic model, or MuJoCo's kinematics from scratch), at the
states of the run.

MuJoCo is an optional dependency (``pip install -e ".[bench]"``); without it the script
says so and exits with status 0.

    python benchmarks/peer_mujoco.py [--duration 60] [--repeats 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import numpy as np

try:
    import mujoco
except ImportError:  # the optional "bench" extra
    mujoco = None

from pydrake.multibody.parsing import PackageMap

from drake_mm.analysis.metrics import compute_metrics
from drake_mm.control.laws.compensation import PlatformCompensationLaw
from drake_mm.control.laws.composite_adaptation import N_PREDICTION_FILTERS
from drake_mm.control.laws.platform_model import N_CHI_PLATFORM
from drake_mm.control.systems.dynamic_compensator import platform_com_offset
from drake_mm.control.laws.kinematic_control import KinematicControlLaw, SecondaryTask
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.curves import make_trajectory
from drake_mm.pipeline.run import versions
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import collect_log, prepare_run, simulate
from drake_mm.robot.low_level_loops import low_level_generalized_forces
from drake_mm.robot.model import models_dir, platform_qdot, transformation_matrix
from drake_mm.robot.subsystem import compute_low_level_gains, robot_velocity_limits

SCENARIO = "trajectory_tracking"
#: Allowed difference of the RMS ||h_tilde|| (2nd half) between the two runs (m).
RMS_AGREEMENT = 0.5e-3
#: The performance target (ours): our wall time <= 1.2 x MuJoCo's.
TARGET_RATIO = 1.2
DRAKE_NS = "{http://drake.mit.edu}"


def rms_second_half(t, h_tilde) -> float:
    """RMS of ||h_tilde|| over t >= t0 + (t_end - t0) / 2 (the metric of summary.json)."""
    t = np.asarray(t)
    e = np.linalg.norm(np.asarray(h_tilde), axis=1)
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    return float(np.sqrt(np.mean(e[half] ** 2)))


def load(duration: float):
    """The packaged scenario, run for ``duration`` s."""
    sc = load_scenario(experiment_path(SCENARIO))
    sc.duration = duration
    return sc


# --------------------------------------------------------------------------------------
# ours
# --------------------------------------------------------------------------------------
def run_ours(duration: float) -> dict:
    """One run of the scenario through the pipeline; wall time of the simulation only."""
    start = time.perf_counter()
    run = prepare_run(load(duration))
    build = time.perf_counter() - start
    context, wall, error = simulate(run, progress=False)
    if error:
        raise RuntimeError(f"{SCENARIO} (drake_mm): {error}")
    log = collect_log(run, context)
    rms = compute_metrics(log, run.scenario)["rms_error_second_half_m"]
    # The same definition as the peer's number (checked, so both use one metric).
    assert abs(rms - rms_second_half(log["t"], log["h_tilde"])) < 1e-12, rms
    return {"wall_s": wall, "build_s": build, "rms_m": rms, "log": log,
            "gains": run.station.robot.gains, "kinematics": run.station.kinematics}


# --------------------------------------------------------------------------------------
# the peer: the same robot in MuJoCo
# --------------------------------------------------------------------------------------
def resolve_model(model_url: str) -> Path:
    """File of the robot's URDF (``package://drake_mm/...`` or a path)."""
    if model_url.startswith("package://"):
        package_map = PackageMap()
        package_map.AddPackageXml(str(models_dir() / "package.xml"))
        return Path(package_map.ResolveUrl(model_url))
    return Path(model_url)


def reflected_inertias(urdf_root) -> dict:
    """{joint name: drake:rotor_inertia * drake:gear_ratio**2} from the URDF's transmissions."""
    out = {}
    for transmission in urdf_root.iter("transmission"):
        joint = transmission.find("joint").get("name")
        actuator = transmission.find("actuator")
        rotor = actuator.find(DRAKE_NS + "rotor_inertia")
        gear = actuator.find(DRAKE_NS + "gear_ratio")
        if rotor is None or gear is None:
            raise ValueError(f"transmission of joint {joint!r} has no drake:rotor_inertia "
                             "or drake:gear_ratio")
        out[joint] = float(rotor.get("value")) * float(gear.get("value")) ** 2
    return out


def mujoco_model(config):
    """The robot as a MuJoCo model: (MjModel, MJCF text) (see the module docstring)."""
    urdf = ET.parse(resolve_model(config.model_url)).getroot()
    armature = reflected_inertias(urdf)
    # Keep every link as a body (MuJoCo fuses a URDF's fixed links, and makes the root
    # link the world, by default); visuals are not needed.
    compiler = ET.SubElement(ET.SubElement(urdf, "mujoco"), "compiler")
    compiler.set("fusestatic", "false")
    compiler.set("discardvisual", "true")
    from_urdf = mujoco.MjModel.from_xml_string(ET.tostring(urdf, encoding="unicode"))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "from_urdf.xml"
        mujoco.mj_saveLastXML(str(path), from_urdf)
        mjcf = ET.parse(path).getroot()
    # Now that the platform will have joints, fusing the bodies without joints into
    # their parents (wheels, arm base, end effector) leaves the same mass properties.
    mjcf.find("compiler").set("fusestatic", "true")
    option = ET.SubElement(mjcf, "option", timestep=repr(config.time_step),
                           integrator="Euler")
    ET.SubElement(option, "flag", contact="disable")
    platform = mjcf.find(".//body[@name='platform']")
    if platform is None:
        raise ValueError(f"{config.model_url}: no link named 'platform'")
    base = [("base_x", "slide", "1 0 0", config.rolling_resistance),
            ("base_y", "slide", "0 1 0", config.rolling_resistance),
            ("base_psi", "hinge", "0 0 1", config.yaw_friction)]
    for k, (name, kind, axis, damping) in enumerate(base):
        platform.insert(k, ET.Element("joint", name=name, type=kind, axis=axis,
                                      damping=repr(float(damping))))
    for joint in mjcf.iter("joint"):
        if joint.get("name") in armature:
            joint.set("armature", repr(armature[joint.get("name")]))
    ee = mjcf.find(".//body[@name='end_effector']")
    if ee is None:
        raise ValueError(f"{config.model_url}: no link named 'end_effector'")
    ET.SubElement(ee, "site", name="end_effector")
    text = ET.tostring(mjcf, encoding="unicode")
    model = mujoco.MjModel.from_xml_string(text)
    names = [model.joint(i).name for i in range(model.njnt)]
    if names[:3] != ["base_x", "base_y", "base_psi"] or model.nq != model.nv:
        raise ValueError(f"unexpected MuJoCo joints {names} (nq {model.nq}, nv {model.nv})")
    return model, text


class MujocoPeer:
    """The scenario's closed loop on MuJoCo + numpy (see the module docstring).

    Parameters
    ----------
    scenario : the (valid) trajectory-tracking scenario, adaptive, without obstacles.
    kinematics : :class:`~drake_mm.robot.kinematics.MobileManipulatorKinematics` of the
        scenario's model (the gains, the firmware limits and the model check use it).
    """

    def __init__(self, scenario, kinematics):
        self.sc = sc = scenario
        assert sc.compensator.mode == "adaptive" and not sc.obstacles, \
            "the peer runs the adaptive loop without obstacles"
        self.model, self.mjcf = mujoco_model(sc.robot)
        m = self.model
        self.na = m.nv - 3
        self.site = m.site("end_effector").id
        self.site_body = int(m.site_bodyid[self.site])
        self.kin = kinematics
        # The same gains as the robot's loops (tuned at theta_d of the model).
        q_nominal = np.zeros(kinematics.nq)
        q_nominal[3:] = kinematics.optimal_arm_configuration()[0]
        plant = kinematics.plant
        self.gains = compute_low_level_gains(plant, plant.CreateDefaultContext(),
                                             kinematics.indices, sc.robot, q_nominal)
        self.limits = robot_velocity_limits(sc.robot, kinematics)
        c = sc.controller
        self.secondary = SecondaryTask(c.theta_d, c.k_v)                        # eq. 12
        self.law = KinematicControlLaw(c.K, c.L_K, c.D, c.L_D, c.W, limits=c.limits,
                                       w_threshold=c.w_threshold, damping=c.damping)
        p = sc.compensator
        self.chi_hat0 = p.initial_chi_hat(sc.chi_true)
        # The scenario's compensator as the loop's block builds it: the bound on chi_hat
        # (compensator.bound, the physical set with the model's b), the saturation at
        # the firmware limits with the adaptation frozen there (anti_windup), and
        # composite adaptation with its least-squares gain when the scenario has them.
        composite = p.composite.enabled
        b = platform_com_offset(kinematics, c.theta_d) if p.bound.physical else None
        self.comp = PlatformCompensationLaw(
            p.H, p.K_v, p.L_v, p.gamma, p.Gamma, box=p.bound.projection_box(self.chi_hat0, b),
            limits=self.limits if p.anti_windup else None,
            prediction=(p.composite.K_e, p.composite.tau) if composite else None,
            dead_zone=p.dead_zone,
            least_squares=(p.composite.forgetting
                           if composite and p.composite.gain == "least_squares" else None))
        # The compensator's state: chi_hat, then (composite) the six prediction-error
        # filters at zero and (least squares) the gain's states at gamma^-1.
        parts = [self.chi_hat0]
        if composite:
            parts.append(np.zeros(N_PREDICTION_FILTERS))
            if self.comp.least_squares is not None:
                parts.append(self.comp.initial_gain())
        self.x0 = np.concatenate(parts)
        self.composite = composite
        self.traj = make_trajectory(sc.reference)
        self.gravity_data = mujoco.MjData(m)   # qvel stays 0: mj_rne gives gravity only
        self.rate_data = mujoco.MjData(m)      # q moving at T(q) v_c (J_dot, v_c_dot)
        self.kp = np.asarray(self.gains.kp, dtype=float)
        self.ki = np.asarray(self.gains.ki, dtype=float)
        self.grip = float(self.gains.lateral_damping)
        assert self.gains.gravity_compensation

    def compensator_rates(self, x, v, chi_hat, Phi, v_tilde, v_ref):
        """The rate of the compensator's state ``x``, in the order of the loop's block
        (:mod:`drake_mm.control.systems.dynamic_compensator`): eq. (30) at the estimate
        ``chi_hat``, frozen on saturated channels and projected onto the bound; with
        composite adaptation its prediction-error term, the filters driven by the v_ref
        sent and (least squares) the gain's own rate (all but eq. 30 ours)."""
        law, n = self.comp, N_CHI_PLATFORM
        v_demand = Phi @ chi_hat
        if not self.composite:
            return law.chi_hat_dot(Phi, v_tilde, x[:n], v_demand)
        z = x[n:n + N_PREDICTION_FILTERS]
        gain = None if law.least_squares is None else law.gain(x[n + N_PREDICTION_FILTERS:])
        extra = law.prediction_term(z, v, chi_hat)
        rate = law.weighted(law.unweighted_rate(Phi, v_tilde, chi_hat, v_demand, extra), gain)
        parts = [law.projected(rate, chi_hat, x[:n], gain), law.filter_dot(z, v, v_ref)]
        if law.least_squares is not None:
            parts.append(law.gain_dot(x[n + N_PREDICTION_FILTERS:], z, v))
        return np.concatenate(parts)

    def check_model(self, configurations) -> dict:
        """Largest differences of h, J (w.r.t. v), M and the arm's gravity torque between
        MuJoCo and Drake's plant at ``configurations``."""
        m, d, kin = self.model, mujoco.MjData(self.model), self.kin
        plant = kin.plant
        ctx = plant.CreateDefaultContext()
        qd = kin.indices.qd_index
        worst = {"h_m": 0.0, "J": 0.0, "M": 0.0, "tau_g_Nm": 0.0}
        jacp, M = np.zeros((3, m.nv)), np.zeros((m.nv, m.nv))
        for q in configurations:
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            mujoco.mj_jacSite(m, d, jacp, None, self.site)
            mujoco.mj_fullM(m, d, M)
            q_full = plant.GetPositions(ctx).copy()
            q_full[kin.indices.q_index] = q
            plant.SetPositions(ctx, q_full)
            M_drake = plant.CalcMassMatrix(ctx)[np.ix_(qd, qd)]
            diffs = {"h_m": d.site_xpos[self.site] - kin.h(q),
                     "J": jacp @ transformation_matrix(q, self.na) - kin.J(q),
                     "M": M - M_drake,
                     "tau_g_Nm": self.arm_gravity(q) - kin.arm_gravity_torque(q[3:])}
            for key, diff in diffs.items():
                worst[key] = max(worst[key], float(np.abs(diff).max()))
        return worst

    def arm_gravity(self, qpos):
        """Arm torques holding the arm against gravity: MuJoCo's bias force at zero velocity."""
        m, dg = self.model, self.gravity_data
        dg.qpos[:] = qpos
        mujoco.mj_kinematics(m, dg)
        mujoco.mj_comPos(m, dg)
        out = np.empty(m.nv)
        mujoco.mj_rne(m, dg, 0, out)
        return out[3:]

    def sample(self, d, t):
        """One eq. (8) sample at time ``t`` from the kinematics of ``d``: (v_c, v_c_dot,
        h_tilde).  v_c_dot as the loop's controller has it ("exact"): eq. (8)
        differentiated along the ideal motion (q_dot = T(q) v_c, h_d moving at v_hd, v_hd
        at a_hd) by the law's own rate (:meth:`KinematicControlLaw.rate`), with J_dot from
        MuJoCo's ``mj_jacDot`` on a second MjData moving at q_dot."""
        m, q = self.model, d.qpos
        h_d, v_hd, a_hd = self.traj.value(t), self.traj.derivative(t), self.traj.acceleration(t)
        jacp = np.empty((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, self.site)
        T = transformation_matrix(q, self.na)
        J = jacp @ T                                    # w.r.t. v = [u, w, theta_dot]
        h_tilde = h_d - d.site_xpos[self.site]
        theta = q[3:]
        v0 = self.secondary(theta, 0.0, 0.0)                            # eq. 12, no obstacle
        (v_c, _, _, _), terms = self.law.evaluate(J, h_tilde, v_hd, v0)  # eqs. 7-9 + limits
        # J_dot along q_dot = T(q) v_c: d/dt (jacp T) = jacp_dot T + jacp T_dot
        moving = self.rate_data
        q_dot = platform_qdot(q, v_c)
        moving.qpos[:], moving.qvel[:] = q, q_dot
        mujoco.mj_kinematics(m, moving)
        mujoco.mj_comPos(m, moving)
        mujoco.mj_comVel(m, moving)
        jacp_dot = np.empty((3, m.nv))
        mujoco.mj_jacDot(m, moving, jacp_dot, None, moving.site_xpos[self.site],
                         self.site_body)
        J_dot = jacp_dot @ T
        c, s = math.cos(q[2]), math.sin(q[2])
        J_dot[:, 0] += (-s * jacp[:, 0] + c * jacp[:, 1]) * q_dot[2]   # dT/dt, column u
        v_c_dot = self.law.rate(terms, J_dot, v_hd - J @ v_c, a_hd,
                                self.secondary.rate(theta, v_c[2:]))
        return v_c, v_c_dot, h_tilde

    def loops(self, qvel, psi, v_ref, integral, tau_g, qfrc):
        """The robot's low-level PI loops and tyre grip, in numpy; writes ``qfrc``.

        The same law as :func:`drake_mm.robot.low_level_loops.low_level_generalized_forces`
        (checked against it by :meth:`check_loops`), written for floats.  Returns the
        measured v = [u, omega, theta_dot ...].
        """
        c, s = math.cos(psi), math.sin(psi)
        v = np.empty(self.na + 2)
        v[0] = c * qvel[0] + s * qvel[1]                    # u
        v[1:] = qvel[2:]                                    # omega, theta_dot
        effort = self.kp * (v_ref - v) + self.ki * integral
        f_lateral = -self.grip * (c * qvel[1] - s * qvel[0])  # tyre grip
        f_forward = effort[0]
        qfrc[0] = c * f_forward - s * f_lateral
        qfrc[1] = s * f_forward + c * f_lateral
        qfrc[2] = effort[1]
        qfrc[3:] = effort[2:] + tau_g
        return v

    def encoders(self, qvel, psi):
        """v = [u, omega, theta_dot ...] from the MuJoCo velocities."""
        v = np.empty(self.na + 2)
        v[0] = math.cos(psi) * qvel[0] + math.sin(psi) * qvel[1]
        v[1:] = qvel[2:]
        return v

    def check_loops(self, n: int = 100) -> float:
        """Largest difference of :meth:`loops` from the loop's own law at random inputs."""
        rng = np.random.default_rng(1)
        worst = 0.0
        qfrc = np.empty(self.na + 3)
        for _ in range(n):
            qvel, psi = rng.normal(size=self.na + 3), rng.uniform(-np.pi, np.pi)
            v_ref, integral = rng.normal(size=self.na + 2), rng.normal(size=self.na + 2)
            tau_g = rng.normal(size=self.na)
            v = self.loops(qvel, psi, v_ref, integral, tau_g, qfrc)
            base, arm, v_law = low_level_generalized_forces(qvel, psi, v_ref, integral,
                                                            self.gains, tau_g)
            scale = 1.0 + np.abs(np.concatenate([base, arm])).max()
            worst = max(worst, float(np.abs(qfrc - np.concatenate([base, arm])).max() / scale),
                        float(np.abs(v - v_law).max()),
                        float(np.abs(self.encoders(qvel, psi) - v_law).max()))
        return worst

    def run(self, duration: float, timed: bool = False) -> dict:
        """Simulate ``duration`` s; returns the wall time and the log (every log_period).

        ``timed``: also time the engine step and the eq. (8) samples (perf_counter
        around them, so the wall time of a timed run is not the benchmark's).
        """
        sc, m = self.sc, self.model
        d = mujoco.MjData(m)
        d.qpos[:] = sc.initial_q
        h_step = float(m.opt.timestep)
        steps = round(duration / h_step)
        every = round(sc.controller.period / h_step)
        log_every = round(sc.log_period / h_step)
        comp, gravity, loops, encoders = self.comp, self.arm_gravity, self.loops, \
            self.encoders
        regressor, estimate, saturate = comp.regressor, comp.estimate, comp.saturate
        rates = self.compensator_rates
        lo, hi = -self.limits, self.limits
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        qpos, qvel, qfrc = d.qpos, d.qvel, d.qfrc_applied
        site_xpos = d.site_xpos[self.site]
        minimum, maximum = np.minimum, np.maximum
        integral = np.zeros(self.na + 2)
        x = self.x0.copy()          # the compensator's state (chi_hat first)
        v_ref = np.empty(self.na + 2)

        def compensate(Phi, chi_hat, v_c):
            """v_ref = [Phi chi_hat (eq. 29), arm v_c], saturated at the limits when the
            compensator has them (ours)."""
            v_ref[:2] = Phi @ chi_hat
            v_ref[2:] = v_c[2:]
            return saturate(v_ref)

        def firmware(v_ref):
            """The robot's firmware clamp of v_ref."""
            return maximum(minimum(v_ref, hi), lo)

        log = {"t": [], "h_tilde": [], "h": [], "q": [], "h_next": [], "q_next": []}
        clock = time.perf_counter
        engine = samples = 0.0
        start = clock()
        step1(m, d)                            # kinematics at the initial state
        v_c, v_c_dot, h_tilde = self.sample(d, 0.0)  # the controller's initialization sample
        Phi, _ = regressor(v_c, v_c_dot, encoders(qvel, qpos[2]))
        for n in range(steps):
            # here d holds x_n and its kinematics (mj_step1 done)
            logged = n % log_every == 0
            if logged:                         # the logger sees the held h_tilde
                log["t"].append(n * h_step)
                log["h_tilde"].append(h_tilde)
                log["h"].append(site_xpos.copy())
                log["q"].append(qpos.copy())
            # the compensator's v_ref (eq. 29), the loops, the gravity feed-forward
            loops(qvel, qpos[2], firmware(compensate(Phi, estimate(x[:N_CHI_PLATFORM]), v_c)),
                  integral, gravity(qpos), qfrc)
            if timed:
                t0 = clock()
            step2(m, d)                        # x_n -> x_{n+1}
            step1(m, d)                        # kinematics of x_{n+1}
            if timed:
                engine += clock() - t0
            if logged:                         # (for the comparison, see compare_logs)
                log["h_next"].append(site_xpos.copy())
                log["q_next"].append(qpos.copy())
            if n and n % every == 0:
                # eq. (8) at t_n: like Drake's controller, it sees the plant's state
                # after the plant's update at t_n
                if timed:
                    t0 = clock()
                v_c, v_c_dot, h_tilde = self.sample(d, n * h_step)
                if timed:
                    samples += clock() - t0
            # continuous states (explicit Euler) from the new state and command
            v = encoders(qvel, qpos[2])
            Phi, v_tilde = regressor(v_c, v_c_dot, v)                      # eqs. 26, 28
            chi_hat = estimate(x[:N_CHI_PLATFORM])
            sent = compensate(Phi, chi_hat, v_c)                                 # eq. 29
            integral = integral + h_step * (firmware(sent) - v)                  # PI
            x = x + h_step * rates(x, v, chi_hat, Phi, v_tilde, sent)            # eq. 30
        wall = clock() - start
        if steps % log_every == 0:
            log["t"].append(steps * h_step)
            log["h_tilde"].append(h_tilde)
            for key, value in (("h", site_xpos), ("q", qpos)):
                log[key].append(value.copy())
                log[key + "_next"].append(value.copy())
        if not np.isfinite(qpos).all():
            raise RuntimeError(f"{SCENARIO} (MuJoCo): the state is not finite: {qpos}")
        log = {key: np.array(value) for key, value in log.items()}
        log["chi_hat_final"] = self.comp.estimate(x[:N_CHI_PLATFORM])
        out = {"wall_s": wall, "rms_m": rms_second_half(log["t"], log["h_tilde"]), "log": log}
        if timed:
            out["engine_step_us"] = 1e6 * engine / steps
            out["eq8_sample_in_loop_us"] = 1e6 * samples / max((steps - 1) // every, 1)
            out["python_per_step_us"] = 1e6 * (wall - engine - samples) / steps
        return out


def compare_logs(ours: dict, peer: dict) -> dict:
    """Largest differences of h and q between the two runs at the logged samples.

    Drake's logger samples at k * log_period, computed in floating point; at some of
    those times it runs one plant step after the plant's update there.  Each logged
    sample of ours is therefore compared with the peer's state at that step and at the
    next, and the closer one is kept; ``late_samples`` counts the samples where the next
    step was the closer.
    """
    if ours["t"].shape != peer["t"].shape or not np.allclose(ours["t"], peer["t"]):
        raise RuntimeError(f"the logs are sampled differently: {len(ours['t'])} against "
                           f"{len(peer['t'])} samples")
    out = {"samples": len(ours["t"])}
    for key in ("h", "q"):
        now = np.abs(ours[key] - peer[key]).max(axis=1)
        nxt = np.abs(ours[key] - peer[key + "_next"]).max(axis=1)
        out[f"max_{key}_difference"] = float(np.minimum(now, nxt).max())
        if key == "h":
            out["late_samples"] = int(np.count_nonzero(nxt < now))
    return out


def eq8_sample_costs(peer: MujocoPeer, kinematics, states, repeat: int = 5) -> dict:
    """us of one controller sample outside the loop, at the run's states, on both sides:
    reference + h, J + eq. (8) + its exact rate; ours with h, J and J_dot from the
    functions generated from the model's symbolic plant
    (:meth:`KinematicController.compute_with_rate`), the peer's with MuJoCo's kinematics
    computed for the state (``mj_kinematics``, ``mj_comPos``) and ``mj_jacDot``."""
    sc = peer.sc
    controller = KinematicController(kinematics, sc.controller)
    traj, v_obs = peer.traj, np.zeros(2)
    m, d = peer.model, mujoco.MjData(peer.model)
    clock = time.perf_counter
    times = {"ours_drake_us": [], "peer_mujoco_us": []}
    ts = np.arange(len(states)) * sc.log_period
    for _ in range(repeat):
        start = clock()
        for t, q in zip(ts, states):
            controller.compute_with_rate(q, traj.value(t), traj.derivative(t), v_obs,
                                         traj.acceleration(t))
        times["ours_drake_us"].append(1e6 * (clock() - start) / len(states))
        start = clock()
        for t, q in zip(ts, states):
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            peer.sample(d, t)
        times["peer_mujoco_us"].append(1e6 * (clock() - start) / len(states))
    return {key: statistics.median(value) for key, value in times.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated s (60)")
    parser.add_argument("--repeats", type=int, default=3, help="repetitions of each (3)")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    if not (np.isfinite(args.duration) and args.duration > 0):
        parser.error(f"--duration {args.duration}: must be > 0")
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: must be >= 1")
    if mujoco is None:
        print("peer_mujoco: MuJoCo is not installed, nothing measured "
              "(install it with: pip install -e \".[bench]\")")
        return 0
    D, R = args.duration, args.repeats

    # Repetitions interleaved (ours, MuJoCo, ours, MuJoCo ...): a slow spell of the
    # shared machine then falls on both sides of a round.
    ours_rounds, peer_rounds = [], []
    peer = None
    for rep in range(R):
        ours = run_ours(D)
        if peer is None:
            start = time.perf_counter()
            peer = MujocoPeer(load(D), ours["kinematics"])
            peer_build = time.perf_counter() - start
            mine, robot = peer.gains, ours["gains"]
            if not (np.array_equal(mine.kp, robot.kp) and np.array_equal(mine.ki, robot.ki)
                    and mine.lateral_damping == robot.lateral_damping):
                raise RuntimeError(f"the peer's gains {mine} are not the robot's {robot}")
            loops_error = peer.check_loops()
            if loops_error > 1e-12:
                raise RuntimeError(f"the peer's PI loops differ from the loop's law by "
                                   f"{loops_error:.2e}")
        ours_rounds.append(ours)
        peer_rounds.append(peer.run(D))
        print(f"repetition {rep + 1}/{R} done", file=sys.stderr, flush=True)
    timed = peer.run(D, timed=True)

    rng = np.random.default_rng(0)
    configurations = [np.asarray(peer.sc.initial_q, float)] + [
        np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi, 1),
                        rng.uniform(-1.5, 1.5, peer.na)]) for _ in range(4)]
    model_check = peer.check_model(configurations)
    log_o, log_p = ours_rounds[0]["log"], peer_rounds[0]["log"]
    eq8 = eq8_sample_costs(peer, peer.kin, log_o["q"])

    walls_ours = [r["wall_s"] for r in ours_rounds]
    walls_peer = [r["wall_s"] for r in peer_rounds]
    ratios = [a / b for a, b in zip(walls_ours, walls_peer)]
    wall_ours, wall_peer = statistics.median(walls_ours), statistics.median(walls_peer)
    ratio = statistics.median(ratios)
    rms_ours, rms_peer = ours_rounds[0]["rms_m"], peer_rounds[0]["rms_m"]
    compared = compare_logs(log_o, log_p)
    dchi = float(np.abs(log_o["chi_hat"][-1] - log_p["chi_hat_final"]).max())
    agree = abs(rms_ours - rms_peer) <= RMS_AGREEMENT
    drake_version = metadata.version("drake")

    print(f"peer benchmark: {SCENARIO}, {D:g} s simulated, plant step "
          f"{peer.model.opt.timestep * 1e3:g} ms, controller "
          f"{peer.sc.controller.period * 1e3:g} ms")
    print(f"  medians of {R} interleaved repetitions; drake {drake_version}, "
          f"mujoco {mujoco.__version__}, numpy {np.__version__}")
    print("model check, MuJoCo against Drake's plant at 5 configurations (max abs diff):")
    print("  " + ", ".join(f"{k} {v:.1e}" for k, v in model_check.items())
          + f"; PI loops against the loop's law {loops_error:.1e}")
    print(f"{'':48s} {'wall s':>7s} {'RTF':>6s}  RMS |h_tilde| 2nd half")
    print(f"{'drake_mm (Drake; C++ blocks, Python controller)':48s} {wall_ours:7.3f} "
          f"{D / wall_ours:6.1f} {rms_ours * 1e3:10.3f} mm")
    print(f"{'MuJoCo + numpy (loops in Python every step)':48s} {wall_peer:7.3f} "
          f"{D / wall_peer:6.1f} {rms_peer * 1e3:10.3f} mm")
    print(f"ratio ours / MuJoCo: {ratio:.2f} x (rounds: {', '.join(f'{r:.2f}' for r in ratios)})"
          f"   (target <= {TARGET_RATIO}: {'met' if ratio <= TARGET_RATIO else 'not met'})")
    print(f"RMS |h_tilde| difference {abs(rms_ours - rms_peer) * 1e3:.4f} mm (allowed "
          f"{RMS_AGREEMENT * 1e3:g} mm): {'agree' if agree else 'DISAGREE'}")
    print(f"at the {compared['samples']} logged samples: max |h_ours - h_peer| "
          f"{compared['max_h_difference']:.1e} m, max |q_ours - q_peer| "
          f"{compared['max_q_difference']:.1e}")
    print(f"  ({compared['late_samples']} samples logged by Drake one plant step late), "
          f"final chi_hat max diff {dchi:.1e}")
    print(f"MuJoCo side, one instrumented run, per call: engine step (mj_step2 + mj_step1) "
          f"{timed['engine_step_us']:.1f} us,")
    print(f"  eq. (8) sample {timed['eq8_sample_in_loop_us']:.1f} us; the rest in Python "
          f"{timed['python_per_step_us']:.1f} us per plant step")
    print(f"one controller sample outside the loop (reference, h, J, eq. (8) and its rate), "
          f"{len(log_o['q'])} states of the run:")
    print(f"  ours (h, J generated from the model) {eq8['ours_drake_us']:.1f} us, "
          f"MuJoCo {eq8['peer_mujoco_us']:.1f} us")
    print(f"build (not in the wall times): ours "
          f"{statistics.median(r['build_s'] for r in ours_rounds):.2f} s per run, "
          f"MuJoCo model {peer_build:.2f} s once")

    result = {
        "scenario": SCENARIO, "duration_s": D, "repeats": R,
        "versions": {**versions(), "drake": drake_version, "mujoco": mujoco.__version__},
        "ours": {"walls_s": walls_ours, "wall_s": wall_ours, "real_time_factor": D / wall_ours,
                 "rms_error_second_half_m": rms_ours,
                 "build_s": [r["build_s"] for r in ours_rounds]},
        "mujoco_peer": {"walls_s": walls_peer, "wall_s": wall_peer,
                        "real_time_factor": D / wall_peer, "rms_error_second_half_m": rms_peer,
                        "build_s": peer_build,
                        "engine_step_us": timed["engine_step_us"],
                        "eq8_sample_in_loop_us": timed["eq8_sample_in_loop_us"],
                        "python_per_step_us": timed["python_per_step_us"]},
        "ratio_ours_over_mujoco": ratio, "ratios_per_round": ratios,
        "target_ratio": TARGET_RATIO, "target_met": ratio <= TARGET_RATIO,
        "rms_difference_m": abs(rms_ours - rms_peer), "rms_agreement_m": RMS_AGREEMENT,
        "rms_agree": agree, "logs_compared": compared, "final_chi_hat_max_difference": dchi,
        "eq8_sample_outside_loop_us": eq8, "model_check_max_abs_difference": model_check,
        "pi_loops_max_difference": loops_error,
    }
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())

"""``drake-mm init-robot``: the paper's four experiments written for a user's robot.

:func:`init_robot` loads the user's model with its ``robot`` options, takes each of the
paper's shipped scenario files (``drake_mm/scenarios/NAME.yaml``: the paper's gains
and ours), puts the user's robot in it, lets the model imply every per-joint and
per-robot value (:func:`drake_mm.pipeline.model_defaults.fill_model_defaults`: theta_d,
the per-joint gains, weights and limits, the firmware limits, chi_true), and adapts what
the paper chose for its own robot's size (ours):

- the heights: the paper's h_d heights (0.55 m, 0.47 m) were set for its arm, whose end
  effector is at 0.49 m at theta_d; here each is the user's arm's height at theta_d plus
  the same difference (0.06 m, -0.02 m), inside the arm's reach;
- the start: point stabilisation from the paper's platform pose with the arm at zero (the
  arm straight, joint limits permitting); the others with the arm at theta_d and the
  platform placed so that h starts 0.1 m to the right of h_d(0), as the shipped files do
  (:func:`~drake_mm.pipeline.model_defaults.start_near_reference`, what any scenario on a
  user's robot gets);
- theta_1d = pi in point stabilisation (the paper's) when the first vertical joint's
  limits allow it, else the optimum's value;
- the obstacle: where the platform passes at the time it passed the paper's obstacle in
  the shipped file, at the same side offset, high enough to cut the scan plane and below
  the arm.

Each file is written with every value (``dump_scenario``), each line that was decided
here or by the model marked with a comment saying where it came from.  The decisions are
returned for the command to print.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from drake_mm.scenarios import SCENARIOS_DIR, PAPER_EXPERIMENTS
from drake_mm.pipeline.model_defaults import fill_model_defaults, start_near_reference
from drake_mm.pipeline.scenario import ScenarioError, dump_scenario, load_scenario
from drake_mm.pipeline.validation import check_scenario, kinematics_for
from drake_mm.robot.facts import arm_height_range

__all__ = ["InitRobotResult", "init_robot"]

#: Room kept inside the arm's reach for the heights (m; ours).
REACH_MARGIN = 0.02
#: W of a slide (a torso lift) in every file (ours): eq. (8) knows no joint limit, and a
#: slide as cheap as the other channels is driven to its end by the task (then the z
#: error grows while the controller still counts on it); dear, it stays near theta_d.
SLIDE_WEIGHT = 1000.0


@dataclasses.dataclass
class InitRobotResult:
    """What :func:`init_robot` wrote and decided.

    Attributes
    ----------
    files : the scenario files written.
    decisions : lines saying what was decided and why (robot-wide first).
    """

    files: list
    decisions: list


def _paper_theta_d_height() -> float:
    """The paper's robot's end-effector height at its theta_d (the shipped model)."""
    from drake_mm.schema import Scenario

    sc = Scenario()
    kin = kinematics_for(sc.robot)
    return float(kin.h(np.asarray(sc.initial_q, dtype=float))[2])


def _annotate(text: str, sources: dict) -> str:
    """The YAML text with ``# source`` after each line of a key in ``sources``
    (``section.key`` or a top-level ``key``)."""
    out, section = [], None
    for line in text.splitlines():
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        key = stripped.split(":", 1)[0] if ":" in stripped and not stripped.startswith("-") \
            else None
        if indent == 0 and key:
            section = key
        field = key if indent == 0 else (f"{section}.{key}" if key and indent == 2 else None)
        if field in sources:
            line = f"{line}   # {sources[field]}"
        out.append(line)
    return "\n".join(out) + "\n"


#: Where the values kept from the shipped files come from.
KEPT = {
    "controller.K": "paper", "controller.L_K": "paper", "compensator.H": "paper",
    "compensator.initial_error": "paper", "obstacle_avoidance.k_uobs": "paper",
    "obstacle_avoidance.k_wobs": "paper", "compensator.mode": "paper (platform compensated)",
    "controller.period": "ours", "compensator.K_v": "ours", "compensator.gamma": "ours",
    "compensator.Gamma": "ours", "compensator.L_v": "ours", "duration": "ours",
    "obstacle_avoidance.r": "ours", "sensor.max_range": "ours",
}


def init_robot(model_url, folder, *, platform_body: str, end_effector_frame: str,
               arm_joints=(), end_effector_offset=(0.0, 0.0, 0.0), locked_joints=None,
               packages=None, unreadable_meshes: str = "error",
               prefix: str = "") -> InitRobotResult:
    """Write the paper's four scenarios for a robot into ``folder`` (see the module).

    Raises
    ------
    ScenarioError
        Naming the option, for a model or an option that cannot be used (the same
        checks as a run's); a written file is checked as a run would check it.
    """
    from drake_mm.schema import KinematicControllerParams, RobotConfig, Scenario

    path = Path(model_url)
    url = str(model_url) if str(model_url).startswith("package://") else str(path.resolve())
    robot = RobotConfig(model_url=url, platform_body=platform_body,
                        end_effector_frame=end_effector_frame,
                        end_effector_offset=[float(x) for x in end_effector_offset],
                        arm_joints=list(arm_joints), locked_joints=dict(locked_joints or {}),
                        packages={k: str(Path(v).resolve()) for k, v in
                                  (packages or {}).items()},
                        unreadable_meshes=unreadable_meshes)
    try:
        robot.validate()
    except ValueError as err:
        raise ScenarioError(str(err)) from err
    kin = kinematics_for(robot)
    z_lo, z_hi = arm_height_range(kin)
    paper_height = _paper_theta_d_height()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    decisions = [f"arm joints: {', '.join(kin.layout.arm_joints)}"] + kin.layout.notes()
    files = []
    for name in PAPER_EXPERIMENTS:
        sc = load_scenario(SCENARIOS_DIR / f"{name}.yaml")
        shipped = Scenario()
        sc.name = f"{prefix}{name}"
        sc.robot = dataclasses.replace(robot)
        ctrl_default = KinematicControllerParams()
        arm_weight = max(sc.controller.W[2:])      # the shipped file's, for every joint
        for field in ("theta_d", "k_v", "W", "D", "L_D", "limits"):
            setattr(sc.controller, field, list(getattr(ctrl_default, field)))
        sc.initial_q = list(shipped.initial_q)
        sc.chi_true = list(shipped.chi_true)
        # eq. (30) alone: the shipped files' least-squares composite gains (gamma up to
        # 1000 on theta_3) are chosen for the shipped robot's chi
        sc.compensator.gamma = [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]
        sc.compensator.composite = dataclasses.replace(sc.compensator.composite,
                                                       enabled=False)
        sources = {k: v for k, v in KEPT.items()}
        sources["compensator.composite"] = ("ours: off (eq. 30 alone); the shipped "
                                            "files' gains are tuned for their robot")
        filled = fill_model_defaults(sc, kin)
        sources.update({k: f"model: {v}" for k, v in filled.items()})
        if arm_weight != 1.0:
            sc.controller.W = list(sc.controller.W[:2]) + [float(arm_weight)] * kin.na
            sources["controller.W"] = (f"ours: the shipped file's arm weight {arm_weight:g} "
                                       "for every joint (the platform tracks, the arm stays "
                                       "near theta_d)")
        slides = kin.prismatic_joints()
        for k in slides:
            sc.controller.W[2 + k] = max(sc.controller.W[2 + k], SLIDE_WEIGHT)
        if slides:
            sources["controller.W"] = sources.get("controller.W", "ours") + (
                f"; {SLIDE_WEIGHT:g} for the slides "
                f"({', '.join(kin.indices.arm_joints[k].name() for k in slides)}: kept near "
                "theta_d, eq. 8 knows no joint limit)")
        theta_opt = np.asarray(sc.controller.theta_d, dtype=float)
        z_opt = float(kin.h(np.concatenate([[0.0, 0.0, 0.0], theta_opt]))[2])
        ref = sc.reference

        def height(z_paper, where):
            z = z_opt + (z_paper - paper_height)
            z = float(min(max(z, z_lo + REACH_MARGIN), z_hi - REACH_MARGIN))
            sources[where] = (f"ours: the paper's {z_paper:g} m relative to its arm's height "
                              f"at theta_d ({paper_height:.3f} m), on this arm's "
                              f"({z_opt:.3f} m), inside the reach [{z_lo:.3f}, {z_hi:.3f}] m")
            return z

        if ref.problem == "point_stabilization":
            ref.target = [float(ref.target[0]), float(ref.target[1]),
                          height(ref.target[2], "reference.target")]
            lo, hi = kin.joint_limits()
            vertical = kin.leading_vertical_joints()
            if vertical and lo[vertical[0]] <= math.pi <= hi[vertical[0]]:
                sc.controller.theta_d[vertical[0]] = math.pi
                sources["controller.theta_d"] = ("paper: theta_1d = pi in this experiment; "
                                                 "the rest the model's optimum")
            elif vertical:
                decisions.append(f"{sc.name}: theta_1d stays {theta_opt[vertical[0]]:.4g} "
                                 f"(joint {kin.indices.arm_joints[vertical[0]].name()}'s "
                                 f"limits [{lo[vertical[0]]:.4g}, {hi[vertical[0]]:.4g}] "
                                 "do not allow the paper's pi)")
            straight = np.clip(np.zeros(kin.na), lo, hi)
            straight[slides] = theta_opt[slides]
            sc.initial_q = [0.0, -0.5, 0.0] + [float(x) for x in straight]
            sources["initial_q"] = ("paper: platform [0, -0.5, 0], the arm at 0 (straight; "
                                    "a slide at theta_d)")
            h0 = kin.h(np.asarray(sc.initial_q))
            e0 = float(np.linalg.norm(np.asarray(ref.target) - h0))
            if e0 > 0.9 * sc.guards.max_error:
                sc.guards.max_error = float(math.ceil(1.5 * e0))
                sources["guards.max_error"] = "ours: 1.5 x the start's distance to h_d"
        else:
            ref.paper.z = height(ref.paper.z, "reference.paper")
            sc.initial_q = start_near_reference(sc, kin)   # h_d(0) moved with the height
            if sc.obstacles:
                _place_obstacles(sc, kin, sources)
        check_scenario(sc)    # as a run checks it (with the model's values filled in)
        text = _annotate(dump_scenario(sc), sources)
        out = folder / f"{sc.name}.yaml"
        header = (f"# {name} of the paper (section 5) for {url}, written by drake-mm "
                  "init-robot.\n# Each value is the shipped file's (paper or ours) unless "
                  "its line says where it came from.\n")
        out.write_text(header + text)
        files.append(out)
        for field, source in filled.items():
            line = f"{field}: {source}"
            if line not in decisions:
                decisions.append(line)
    return InitRobotResult(files=files, decisions=decisions)


def _place_obstacles(sc, kin, sources) -> None:
    """Move each obstacle to where this robot's platform passes at the time the shipped
    robot's passed it (the platform estimated at h_d - R(heading) [arm reach, 0]), at the
    same side offset; its height above the scan plane and below the arm."""
    from drake_mm.control.systems.range_sensor import scanner_mount
    from drake_mm.pipeline.curves import make_trajectory
    from drake_mm.schema import Scenario

    shipped = Scenario()
    shipped_kin = kinematics_for(shipped.robot)

    def reach(k, theta):
        return float(k.h(np.concatenate([[0.0, 0.0, 0.0], theta]))[0])

    traj = make_trajectory(sc.reference)
    t = np.arange(0.0, sc.duration, 0.05)
    h = np.array([traj.value(float(x)) for x in t])[:, :2]
    d = np.gradient(h, t, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    along = np.column_stack([np.cos(heading), np.sin(heading)])
    left = np.column_stack([-np.sin(heading), np.cos(heading)])
    paper_reach = reach(shipped_kin, np.asarray(shipped.controller.theta_d, dtype=float))
    our_reach = reach(kin, np.asarray(sc.controller.theta_d, dtype=float))
    mount = scanner_mount(sc.sensor, kin)
    for obs in sc.obstacles:
        p_paper = h - paper_reach * along
        k = int(np.argmin(np.linalg.norm(p_paper - obs.position, axis=1)))
        side = float(np.dot(np.asarray(obs.position) - p_paper[k], left[k]))
        p = h[k] - our_reach * along[k] + side * left[k]
        obs.position = [float(p[0]), float(p[1])]
        obs.height = float(max(obs.height, mount[2] + 0.05))
    sources["obstacles"] = ("ours: where the platform passes at the time the paper's "
                            "robot passed the shipped obstacle, at its side offset")

"""The safety layer's look-ahead (ours): steer round an obstacle before the dampers must slow.

The velocity dampers of :mod:`drake_mm.control.laws.safety` are first order: they see
how fast each distance shrinks *now*.  Ahead of an obstacle a first-order view cannot
see that turning helps later (turning first swings a front corner towards the
obstacle), so the command closest to v_c slows the platform down, and the end effector
falls behind.  The look-ahead is the standard dynamic-window idea (Fox, Burgard & Thrun
1997) on the same remembered obstacle points: every platform command (u, omega) held
for a horizon T traces an arc of eq. (1)

    psi(t) = omega t,  x(t) = u t sin(omega t)/(omega t),
    y(t) = u t (1 - cos(omega t))/(omega t)                                     (L1)

(in the platform's frame at the sample).  An arc is *admissible* when the footprint
stays at least ``clearance`` from every point along it (or, already closer, does not
close in by more than ``slack``).  When eq. (8)'s own arc is admissible, nothing
changes.  Otherwise the target of the layer's QP becomes the admissible candidate whose
arc ends nearest eq. (8)'s, in that arc's end frame a lag counted in full and a
sideways offset at a quarter (the arm takes up a sideways offset, not a lag: keeping
speed while turning beats stopping), with
the arm's command corrected by ``- J_a^+ J_p (v_p - v_c,p)`` so the end effector's
velocity is kept as far as the arm can.  The dampers and limits then apply to that
target as to v_c: safety stays with them; the look-ahead only chooses which way to go.

Floats only; every function takes numpy arrays and returns new ones.
"""

from __future__ import annotations

import numpy as np

__all__ = ["arc_poses", "arc_clearance", "candidates", "choose_arc", "reference_miss",
           "reach_excess", "arm_compensation"]


def arc_poses(u, omega, times) -> np.ndarray:
    """(L1): the poses (x, y, psi) of a unicycle holding (u, omega) from (0, 0, 0).

    Parameters
    ----------
    u, omega : (c,) candidate commands (m/s, rad/s).
    times : (k,) s.

    Returns
    -------
    (c, k, 3) poses in the platform's frame at time 0.
    """
    u = np.asarray(u, dtype=float)[:, None]
    a = np.asarray(omega, dtype=float)[:, None] * np.asarray(times, dtype=float)[None, :]
    s = u * np.asarray(times, dtype=float)[None, :]
    # sin(a)/a and (1 - cos a)/a = sin(a/2) (sin(a/2)/(a/2)), both exact at a = 0
    x = s * np.sinc(a / np.pi)
    y = s * np.sin(0.5 * a) * np.sinc(a / (2.0 * np.pi))
    return np.stack([x, y, a], axis=-1)


def arc_clearance(points_B, footprint, poses) -> np.ndarray:
    """The smallest distance of the footprint rectangle to the points, per arc.

    Parameters
    ----------
    points_B : (n, 2) obstacle points in the platform's frame at time 0 (m).
    footprint : (cx, cy, half_x, half_y) of the platform in its frame (m).
    poses : (c, k, 3) from :func:`arc_poses`.

    Returns
    -------
    (c,) the minimum over the k poses and the n points (inf for no points).
    """
    p = np.asarray(points_B, dtype=float).reshape(-1, 2)
    if not len(p):
        return np.full(poses.shape[0], np.inf)
    cx, cy, hx, hy = footprint
    c, s = np.cos(poses[..., 2])[..., None], np.sin(poses[..., 2])[..., None]
    dx = p[None, None, :, 0] - poses[..., 0, None]
    dy = p[None, None, :, 1] - poses[..., 1, None]
    xb, yb = c * dx + s * dy - cx, -s * dx + c * dy - cy     # (c, k, n) in each pose's frame
    ex = np.maximum(np.abs(xb) - hx, 0.0)
    ey = np.maximum(np.abs(yb) - hy, 0.0)
    return np.sqrt(ex * ex + ey * ey).min(axis=(1, 2))


def candidates(u_c: float, omega_c: float, u_max: float, omega_max: float,
               n_u: int = 7, n_omega: int = 25):
    """The candidate platform commands, by speed level.

    Returns
    -------
    speeds : (n_u,) forward speeds from min(max(u_c, 0), u_max) down to 0 (m/s).
    omegas : (n_omega + 1,) turn rates -omega_max .. omega_max and eq. (8)'s omega_c
        (clipped to them) (rad/s); every speed is tried with every turn rate.
    """
    speeds = np.linspace(min(max(u_c, 0.0), u_max), 0.0, n_u)
    omegas = np.append(np.linspace(-omega_max, omega_max, n_omega),
                       np.clip(omega_c, -omega_max, omega_max))
    return speeds, omegas


def choose_arc(points_B, footprint, u_c: float, omega_c: float, *, horizon: float,
               clearance: float, slack: float, u_max: float, omega_max: float,
               lateral_weight: float = 0.25, steps: int = 8, release: float = 0.0,
               reference=None, held_weight: float = 0.25):
    """The platform command of the look-ahead.

    Parameters
    ----------
    points_B : (n, 2) remembered obstacle points in the platform's frame (m).
    footprint : (cx, cy, half_x, half_y) (m).
    u_c, omega_c : eq. (8)'s platform command.
    horizon : s, T.
    clearance : m, the distance an admissible arc keeps from every point.
    slack : m, how much an arc may close in where the footprint is already nearer than
        ``clearance`` (it must not come closer than its distance now minus this).
    u_max, omega_max : the candidates' bounds.
    lateral_weight : the score's weight of a sideways offset against a lag.
    steps : poses per arc.
    release : m; eq. (8)'s arc counts as free only with this much more clearance (the
        look-ahead steered at the last evaluation: no flip-flop at the bound).
    reference : None, or ``(ee_B, target_B)`` (ours): the end effector's ground point
        now and the reference's h_d at the end of the horizon, both (2,) in the
        platform's frame (m).  Then the score of an arc is how much farther the target
        is from the platform at the arc's end than the end effector is from it now
        (:func:`reach_excess`: the arm would have to reach out further), plus
        ``held_weight`` times how far the end effector, carried by the platform with
        the arm held as it is now, ends from it (:func:`reference_miss`).  Eq. (8)'s own
        arc, held over the horizon, goes straight where the reference bends, and does
        not tell on which side of an obstacle the reference lies.
    held_weight : the weight of :func:`reference_miss` in that score.

    Returns
    -------
    ``(u, omega, how)``: ``how`` "free" (eq. 8's arc is admissible: (u_c, omega_c)
    returned as given), "steered" (at the fastest speed with an admissible arc, the
    one ending nearest eq. 8's), or "none" (no candidate is admissible: (u_c,
    omega_c) as given, the dampers alone decide).
    """
    p = np.asarray(points_B, dtype=float).reshape(-1, 2)
    times = horizon * np.arange(1, steps + 1) / steps
    if not len(p) or u_c < 0.0:
        return u_c, omega_c, "free"
    now = arc_clearance(p, footprint, np.zeros((1, 1, 3)))[0]
    bound = min(clearance, now - slack)
    nominal = arc_poses([u_c], [omega_c], times)
    if arc_clearance(p, footprint, nominal)[0] >= bound + release:
        return u_c, omega_c, "free"
    end_c, end_s = np.cos(nominal[0, -1, 2]), np.sin(nominal[0, -1, 2])
    speeds, w = candidates(u_c, omega_c, u_max, omega_max)
    # Speed first: the fastest speed with an admissible arc (slowing down is the
    # dampers' last resort, and a lag the arm cannot take up), then the score among
    # its arcs: where the platform ends the horizon against eq. (8)'s arc, in the frame
    # of that arc's end, falling behind (or ahead) counted in full, a sideways offset by
    # ``lateral_weight`` (the arm takes up a sideways offset, not a lag).
    for speed in speeds:
        poses = arc_poses(np.full(len(w), speed), w, times)
        ok = arc_clearance(p, footprint, poses) >= bound
        if not np.any(ok):
            continue
        if reference is None:
            end = poses[:, -1, :2] - nominal[0, -1, :2]
            along = end_c * end[:, 0] + end_s * end[:, 1]
            across = -end_s * end[:, 0] + end_c * end[:, 1]
            miss = np.abs(along) + lateral_weight * np.abs(across)
        else:
            miss = (reach_excess(poses[:, -1, :], *reference)
                    + held_weight * reference_miss(poses[:, -1, :], *reference))
        # Ties (a symmetric layout) go to the smaller change of omega: no flip-flop.
        score = miss + 1e-3 * np.abs(w - omega_c)
        k = int(np.argmin(np.where(ok, score, np.inf)))
        return float(speed), float(w[k]), "steered"
    return u_c, omega_c, "none"


def reference_miss(end_poses, ee_B, target_B) -> np.ndarray:
    """(ours) How far (m) the end effector ends from ``target_B`` when the platform ends
    at each of ``end_poses`` (c, 3) (platform frame at time 0) carrying the arm as it
    is now: its ground point ``ee_B`` moved rigidly with the platform."""
    e = np.asarray(ee_B, dtype=float)
    c, s = np.cos(end_poses[:, 2]), np.sin(end_poses[:, 2])
    x = end_poses[:, 0] + c * e[0] - s * e[1]
    y = end_poses[:, 1] + s * e[0] + c * e[1]
    return np.hypot(x - target_B[0], y - target_B[1])


def reach_excess(end_poses, ee_B, target_B) -> np.ndarray:
    """(ours) How much farther (m, >= 0) ``target_B`` is from the platform's reference
    point when it ends at each of ``end_poses`` (c, 3) than the end effector's ground
    point ``ee_B`` is from it now: how much further the arm would have to reach."""
    r0 = float(np.hypot(*np.asarray(ee_B, dtype=float)))
    far = np.hypot(end_poses[:, 0] - target_B[0], end_poses[:, 1] - target_B[1])
    return np.maximum(far - r0, 0.0)


def arm_compensation(J, dv_platform, v_arm=None, limits=None) -> np.ndarray:
    """The arm's command change keeping the end effector's velocity (least squares):
    ``-J_a^+ J_p dv_p`` with J = [J_p | J_a] the task Jacobian of eq. (5) (3 x nv).

    Damped (1e-4) so a singular arm gives a bounded change.  With the arm's command
    ``v_arm`` and its ``limits`` given, the change is scaled down (its direction kept)
    so that ``v_arm + change`` stays within them: an arm that cannot take up the
    platform's change takes up what it can, no jump beyond its limits."""
    J = np.asarray(J, dtype=float)
    Jp, Ja = J[:, :2], J[:, 2:]
    rhs = -Jp @ np.asarray(dv_platform, dtype=float)
    lam = 1e-4
    dq = Ja.T @ np.linalg.solve(Ja @ Ja.T + lam * np.eye(Ja.shape[0]), rhs)
    if v_arm is None or limits is None:
        return dq
    v = np.asarray(v_arm, dtype=float)
    lim = np.asarray(limits, dtype=float)
    room = np.where(dq > 0, lim - v, np.where(dq < 0, -lim - v, np.inf))
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(dq != 0, room / dq, np.inf)
    return dq * float(np.clip(np.min(scale, initial=1.0), 0.0, 1.0))

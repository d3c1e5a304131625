"""Facts about a mobile manipulator computed from its robot model alone.

Pure helpers of the model (a :class:`~drake_mm.robot.kinematics.MobileManipulatorKinematics`,
a URDF's parsed XML, a model URL), with nothing from a scenario: the end effector's height
range over the arm's joint limits (:func:`arm_height_range`, cached per model), the masses
and inertias a URDF writes (:func:`model_inertials`), and whether a model URL is one of
this package's (:func:`is_shipped_model`) and the platform's footprint on the floor
(:func:`platform_footprint`).  The scenario checks of
:mod:`drake_mm.pipeline.validation` and the defaults a scenario takes from its model
(:mod:`drake_mm.pipeline.model_defaults`) use them.

The platform's speed limits from its drive wheels (:func:`wheel_speed_limits`): a
differential-drive base turning its wheels at most at omega_w (the wheel joints' URDF
velocity limit) with wheels of radius r goes at most u_max = omega_w r straight ahead,
and turns at most at 2 u_max / track on the spot (one wheel forward, the other back;
track the distance between the left and right wheels).  The wheels are the joints
:class:`~drake_mm.robot.model.ModelLayout` left free whose axis is across the platform
(y), with a finite velocity limit; r is the radius of the largest cylinder or sphere of
the wheel's link (any role), else the height of the wheel's axis above the platform's
origin (on the floor).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_mm.common.checks import value_text

__all__ = [
    "arm_height_range",
    "model_inertials",
    "is_shipped_model",
    "platform_footprint",
    "WheelLimits",
    "wheel_speed_limits",
]

#: (z_min, z_max) of :func:`arm_height_range`, by the model's key (URL and options).
_HEIGHT_RANGE: dict = {}


def _arm_limits(kin):
    """The arm's joint limits ``(lo, hi)`` of the model, an unbounded side taken as -pi / pi.

    Parameters
    ----------
    kin : MobileManipulatorKinematics
        The robot's kinematics.

    Returns
    -------
    lo, hi : numpy.ndarray
        One value per arm joint (rad).
    """
    lo, hi = kin.joint_limits()
    lo = np.where(np.isfinite(lo), lo, -math.pi)
    hi = np.where(np.isfinite(hi), hi, math.pi)
    return lo, hi


def arm_height_range(kin) -> tuple[float, float]:
    """(z_min, z_max) of the end effector over the arm's joint limits, from the model.

    The platform stands on the floor, so h_z depends only on the arm angles.  Leading
    arm joints whose axis is vertical (a yaw joint at the arm's base) do not change
    any height and are held at 0 (or the nearest limit).  The others are sampled on a
    grid over their limits (about 3000 points; h from the plant) and the best grid
    points are refined with bounded L-BFGS-B using the z row of J.
    Cached on the model's key (URL and options).

    Parameters
    ----------
    kin : MobileManipulatorKinematics
        The robot's kinematics (its ``key`` names the cache entry).

    Returns
    -------
    tuple of float
        ``(z_min, z_max)``, m.
    """
    key = kin.key
    if key in _HEIGHT_RANGE:
        return _HEIGHT_RANGE[key]
    plant = kin.plant
    lo, hi = _arm_limits(kin)
    q0 = np.zeros(kin.nq)
    q0[3:] = np.clip(0.0, lo, hi)

    # Which leading joints turn about the vertical (the base yaw is vertical too).
    vertical = set(kin.leading_vertical_joints())
    free = [k for k in range(kin.na) if k not in vertical]

    if not free:
        z = float(kin.h(q0)[2])
        _HEIGHT_RANGE[key] = (z, z)
        return z, z

    n = int(min(61, max(3, round(3000 ** (1.0 / len(free))))))
    axes = [np.linspace(lo[k], hi[k], n) for k in free]
    grid = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    q = q0.copy()
    zs = np.empty(len(grid))
    for i, th in enumerate(grid):
        q[3 + np.asarray(free)] = th
        zs[i] = kin.h(q)[2]

    from scipy.optimize import minimize

    idx = 3 + np.asarray(free)
    cols = 2 + np.asarray(free)  # J is w.r.t. v = [u, omega, theta_dot...]
    bounds = list(zip(lo[free], hi[free]))

    def refine(sign):
        def f(x):
            qq = q0.copy()
            qq[idx] = x
            h, J = kin.h_and_J(qq)
            return sign * h[2], sign * J[2, cols]

        best = sign * (zs.min() if sign > 0 else zs.max())
        for i in np.argsort(sign * zs)[:3]:
            res = minimize(f, grid[i], jac=True, method="L-BFGS-B", bounds=bounds,
                           options=dict(ftol=1e-15, gtol=1e-12))
            best = min(best, float(res.fun))
        return sign * best

    z_range = (refine(+1.0), refine(-1.0))
    _HEIGHT_RANGE[key] = z_range
    return z_range


def is_shipped_model(url: str) -> bool:
    """A model of this package (``package://drake_mm/...``): its scenarios' values are
    the paper's and ours, written out; a user's model gets the values it implies.

    Parameters
    ----------
    url : str
        The model's URL (``robot.model_url``).

    Returns
    -------
    bool
    """
    return url.startswith("package://drake_mm/")


def model_inertials(root):
    """``(link, mass, I)`` of every ``<link><inertial>`` of a URDF (its parsed XML
    root): the mass and the 3 x 3 rotational inertia as written (Drake's parser
    re-expresses a negative mass as a positive one with a warning, so the file itself
    is read).

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The URDF's parsed root element.

    Yields
    ------
    link : str
        The link's name.
    mass : float
        kg; NaN where the ``<inertial>`` has no ``<mass>``.
    I : numpy.ndarray
        3 x 3, kg m^2; zeros where it has no ``<inertia>``.

    Raises
    ------
    ValueError
        A value that is not a number.
    """
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        m = inertial.find("mass")
        i = inertial.find("inertia")
        mass = float(m.get("value", "nan")) if m is not None else math.nan
        g = {k: float(i.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")} \
            if i is not None else dict.fromkeys(("ixx", "iyy", "izz", "ixy", "ixz", "iyz"), 0.0)
        inertia = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                            [g["ixz"], g["iyz"], g["izz"]]])
        yield link.get("name"), mass, inertia


def platform_footprint(kin):
    """The platform's footprint on the floor in its own frame, from the model.

    Returns ``(shapes, description)``: shapes is a list of ``("poly", (N, 2) array)``
    (the convex hull in the plane of a box, a horizontal or tilted cylinder, a capsule,
    an ellipsoid or a mesh) or ``("circle", centre, radius)`` (a vertical cylinder or a
    sphere), one per collision shape of the platform in the model (``kin``: its
    :class:`MobileManipulatorKinematics`); description is e.g. ``"0.508 x 0.497 m box"``.
    A platform without collision geometry is a ValueError.
    """
    from pydrake.geometry import Box, Cylinder, Sphere

    from drake_mm.common.geometry2d import convex_hull
    from drake_mm.robot.kinematics import shape_outline

    shapes, names = [], []
    for shape, X_BG in kin.platform_collision_shapes():
        R, p = X_BG.rotation().matrix(), X_BG.translation()
        if isinstance(shape, Sphere):
            shapes.append(("circle", p[:2].copy(), float(shape.radius())))
            names.append(f"sphere of radius {value_text(shape.radius())} m")
        elif isinstance(shape, Cylinder) and abs(abs(R[2, 2]) - 1) < 1e-9:
            shapes.append(("circle", p[:2].copy(), float(shape.radius())))
            names.append(f"cylinder of radius {value_text(shape.radius())} m")
        else:
            points = shape_outline(shape, X_BG)
            if points is None:
                continue
            hull = convex_hull(points[:, :2])
            shapes.append(("poly", hull))
            if isinstance(shape, Box):
                names.append(f"{value_text(shape.width())} x {value_text(shape.depth())} m box")
            else:
                extent = hull.max(axis=0) - hull.min(axis=0)
                names.append(f"{type(shape).__name__.lower()} of "
                             f"{value_text(extent[0])} x {value_text(extent[1])} m")
    if not shapes:
        raise ValueError(
            f"the platform link {kin.indices.platform_body.name()!r} has no collision "
            "geometry (needed for the footprint: the obstacle checks, the range sensor, "
            "the safety layer); give it a <collision> shape")
    return shapes, " + ".join(names)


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

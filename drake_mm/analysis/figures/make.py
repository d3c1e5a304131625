"""All the figures of one run's log: :func:`make_figures` checks the log and writes them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

import drake_mm.analysis.figures.canvas as canvas
from drake_mm.analysis.figures.canvas import problem_title
from drake_mm.analysis.figures.obstacles import drawn_clearance, obstacle_figure, safety_figure
from drake_mm.analysis.figures.stroboscopic import stroboscopic_figure
from drake_mm.analysis.figures.time_plots import (
    chi_figure,
    errors_figure,
    joints_figure,
    platform_figure,
    rho_figure,
    speeds_figure,
)
from drake_mm.schema import PROBLEMS

__all__ = ["make_figures"]


#: arrays every log must hold: name -> (trailing shape, None = any width)
_REQUIRED = {
    "t": (),
    "q": (None,),
    "v": (None,),
    "h": (3,),
    "h_d": (3,),
    "h_tilde": (3,),
    "v_c": (None,),
    "v_ref": (None,),
    "chi_hat": (None,),
    "arm_points": (None, 3),
}
#: arrays checked when present (and required by some figures)
_OPTIONAL = {
    "v_hd": (3,),
    "v_obs": (2,),
    "w": (),
    "slip": (),
    "rho": (),
    "s": (),
}


def _default_platform_box():
    """The platform box of the shipped model (the shared kinematics: read once)."""
    from drake_mm.robot.kinematics import shared_kinematics

    return shared_kinematics().platform_box()


def _check_shape(key: str, arr: np.ndarray, trailing: tuple, n: int | None) -> None:
    if arr.ndim != 1 + len(trailing):
        raise ValueError(
            f"log array {key!r} must have {1 + len(trailing)} dimension(s), "
            f"got shape {arr.shape}"
        )
    if n is not None and arr.shape[0] != n:
        raise ValueError(
            f"log array {key!r} has {arr.shape[0]} samples but 't' has {n}"
        )
    for axis, want in enumerate(trailing, start=1):
        if want is not None and arr.shape[axis] != want:
            raise ValueError(
                f"log array {key!r} must have size {want} along axis {axis}, "
                f"got shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"log array {key!r} contains NaN or inf")


def _validate(log: Mapping, problem: str, obstacles: Sequence, limits) -> dict:
    if not isinstance(log, Mapping) and not hasattr(log, "files"):
        raise ValueError("log must be a mapping of array name -> numpy array")
    keys = list(log.files) if hasattr(log, "files") else list(log.keys())
    needed = dict(_REQUIRED)
    if problem == "path_following":
        needed["rho"] = ()
        needed["v_hd"] = (3,)
    if len(obstacles) > 0:
        needed["v_obs"] = (2,)
    missing = [k for k in needed if k not in keys]
    if missing:
        raise ValueError(f"log is missing required array(s): {', '.join(missing)}")

    d: dict[str, np.ndarray] = {}
    for k in keys:
        if k in needed or k in _OPTIONAL:
            try:
                d[k] = np.asarray(log[k], dtype=float)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"log array {k!r} is not numeric: {exc}") from exc

    t = d["t"]
    _check_shape("t", t, (), None)
    n = t.shape[0]
    if n < 2:
        raise ValueError(f"log array 't' needs at least 2 samples, got {n}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("log array 't' must be strictly increasing")
    specs = {**_OPTIONAL, **needed}
    for k, arr in d.items():
        if k != "t":
            _check_shape(k, arr, specs[k], n)

    nq = d["q"].shape[1]
    if nq < 3:
        raise ValueError(f"log array 'q' needs >= 3 columns [x, y, psi, ...], got {nq}")
    na = nq - 3
    for k in ("v", "v_c", "v_ref"):
        if d[k].shape[1] != 2 + na:
            raise ValueError(
                f"log array {k!r} must have 2 + na = {2 + na} columns "
                f"(na = {na} from 'q'), got {d[k].shape[1]}"
            )
    if d["chi_hat"].shape[1] < 1:
        raise ValueError("log array 'chi_hat' has no columns")
    if d["arm_points"].shape[1] < 2:
        raise ValueError("log array 'arm_points' needs at least 2 chain points")

    if limits is not None:
        lim = np.asarray(limits, dtype=float).reshape(-1)
        if lim.shape[0] != 2 + na:
            raise ValueError(
                f"limits must have 2 + na = {2 + na} entries, got {lim.shape[0]}"
            )
        if np.any(~np.isfinite(lim)) or np.any(lim <= 0):
            raise ValueError("limits must be finite and positive")
        d["_limits"] = lim
    return d


def _check_obstacles(obstacles: Sequence) -> list[dict]:
    out = []
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, Mapping):
            raise ValueError(f"obstacles[{i}] must be a dict")
        shape = ob.get("shape")
        try:
            c = np.asarray(ob["center"], dtype=float).reshape(3)
            if shape == "cylinder":
                out.append(dict(shape=shape, center=c, radius=float(ob["radius"]),
                                height=float(ob["height"])))
            elif shape == "box":
                out.append(dict(shape=shape, center=c,
                                size=np.asarray(ob["size"], dtype=float).reshape(3),
                                yaw=float(ob.get("yaw", 0.0))))
            else:
                raise ValueError(f"obstacles[{i}]: unknown shape {shape!r} "
                                 "(expected 'cylinder' or 'box')")
        except (KeyError, TypeError) as exc:
            raise ValueError(f"obstacles[{i}] is malformed: {exc!r}") from exc
    return out


def _check_clearance(clearance, n: int) -> np.ndarray:
    c = np.asarray(clearance, dtype=float)
    if c.shape != (n,):
        raise ValueError(f"clearance must have one value per sample of 't' ({n},), got "
                         f"shape {c.shape}")
    if np.any(np.isnan(c)):
        raise ValueError("clearance contains NaN")
    return c


def make_figures(
    log: Mapping,
    out_dir,
    name: str,
    *,
    platform_size=None,
    platform_height_offset: float = 0.0,
    obstacles=(),
    clearance=None,
    limits=None,
    problem: str = "trajectory_tracking",
    n_snapshots: int = 8,
    dpi: int = 110,
    chi_bounds=None,
    chi_true=None,
    safety_distance: float | None = None,
    blocked: dict | None = None,
) -> list[Path]:
    """Write the paper-style figures of one run as PNG files.

    Parameters
    ----------
    log : mapping of str -> array (e.g. the result of ``np.load("log.npz")``)
        N samples of ``t, q, v, h, h_d, h_tilde, v_c, v_ref, chi_hat,
        arm_points`` (always required); ``v_hd`` and ``rho`` (required for
        path following); ``v_obs`` (required when ``obstacles`` is given);
        ``w, slip, s`` are checked if present.
    out_dir : path-like, created if needed.
    name : file-name prefix; files are ``f"{name}_<what>.png"``.
    platform_size : (length, width, height) of the platform box [m];
        length is along the heading psi.  Default: the box of the shipped model's
        platform (``MobileManipulatorKinematics.platform_box``).
    platform_height_offset : z of the bottom of the platform box [m].
    obstacles : sequence of dicts
        ``{"shape": "cylinder", "center": [x, y, z_center], "radius": r, "height": h}``
        or ``{"shape": "box", "center": [...], "size": [lx, ly, lz], "yaw": yaw}``.
    clearance : None or (N,) the clearance of the run (the smallest distance from the
        platform's collision geometry to an obstacle at each sample,
        :func:`drake_mm.analysis.metrics.platform_clearance`, the ``min_clearance_m``
        of summary.json), drawn in the obstacle figure.  Default, with obstacles:
        computed from the drawn platform box and obstacles.  The log's range-sensor
        reading ``d``, if present, is drawn beside it.
    limits : None or (2 + na,) positive command limits per channel of ``v``;
        drawn as dashed +/- lines on the command plots.
    problem : "point_stabilization" | "trajectory_tracking" | "path_following".
    n_snapshots : number of robot poses in the stroboscopic view.
    dpi : PNG resolution.
    chi_bounds : None or (lower, upper), each of the log's chi_hat width, the box of
        the compensator's bound (``compensator.bound.box``; +-inf where a parameter is
        not bounded): a face is drawn, dashed, on a chi_hat panel when it lies within
        the panel's range (the estimate came near it).
    chi_true : None or the identified chi (the log's chi_hat width), drawn dotted on
        each chi_hat panel.
    safety_distance : m, d_s of the safety layer: with the log's ``safety`` and ``v_s``
        (the layer on) and obstacles, the safety figure (``safety``) is drawn too.
    blocked : summary.json's ``blocked`` (the layer stopped the robot), shown in it.

    Returns
    -------
    list of pathlib.Path, in the order: stroboscopic, errors,
    platform_commands, joint_commands, adaptive_parameters, [rho, speeds],
    [obstacle], [safety].

    Raises
    ------
    ValueError
        on an unknown problem, a missing or malformed log array (the message
        names the array), mismatched sample counts, bad limits or obstacles.
    """
    if problem not in PROBLEMS:
        raise ValueError(f"problem must be one of {PROBLEMS}, got {problem!r}")
    bounds = None
    if chi_bounds is not None:
        width = np.shape(log["chi_hat"])[-1] if "chi_hat" in log else None
        bounds = tuple(np.asarray(b, dtype=float).reshape(-1) for b in chi_bounds)
        if (len(bounds) != 2 or any(b.shape != (width,) for b in bounds)
                or np.isnan(np.concatenate(bounds)).any() or np.any(bounds[0] > bounds[1])):
            raise ValueError(f"chi_bounds must be (lower, upper) of {width} values each, "
                             f"lower <= upper, got {chi_bounds!r}")
    true_chi = None
    if chi_true is not None:
        true_chi = np.asarray(chi_true, dtype=float).reshape(-1)
        width = np.shape(log["chi_hat"])[-1] if "chi_hat" in log else None
        if true_chi.shape != (width,) or not np.isfinite(true_chi).all():
            raise ValueError(f"chi_true must be {width} finite values, got {chi_true!r}")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\"):
        raise ValueError(f"name must be a non-empty file-name prefix, got {name!r}")
    n_snapshots = int(n_snapshots)
    if n_snapshots < 1:
        raise ValueError("n_snapshots must be >= 1")
    if platform_size is None:
        platform_size = _default_platform_box()[:3]
    psize = np.asarray(platform_size, dtype=float).reshape(-1)
    if psize.shape != (3,) or np.any(psize <= 0):
        raise ValueError(f"platform_size must be 3 positive numbers, got {platform_size!r}")
    obstacles = _check_obstacles(list(obstacles or ()))
    d = _validate(log, problem, obstacles, limits)
    z0 = float(platform_height_offset)
    sensed = None
    if obstacles:
        n = d["t"].shape[0]
        clearance = _check_clearance(
            drawn_clearance(d["q"], obstacles, tuple(psize), z0) if clearance is None
            else clearance, n)
        if "d" in (log.files if hasattr(log, "files") else log):
            sensed = np.asarray(log["d"], dtype=float).reshape(-1)
            if sensed.shape != (n,) or np.any(np.isnan(sensed)):
                raise ValueError(f"log array 'd' must have shape ({n},) and no NaN, got "
                                 f"shape {sensed.shape}")

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def saved(fig, what: str) -> Path:
        return canvas.save(fig, out / f"{name}_{what}.png", dpi)

    subtitle = problem_title(problem, obstacles)
    paths = [
        saved(stroboscopic_figure(d, obstacles, tuple(psize), z0, n_snapshots, problem,
                                  subtitle), "stroboscopic"),
        saved(errors_figure(d, subtitle), "errors"),
        saved(platform_figure(d, subtitle), "platform_commands"),
        saved(joints_figure(d, subtitle), "joint_commands"),
        saved(chi_figure(d, subtitle, bounds, true_chi), "adaptive_parameters"),
    ]
    if problem == "path_following":
        paths.append(saved(rho_figure(d, subtitle), "rho"))
        paths.append(saved(speeds_figure(d, subtitle), "speeds"))
    if obstacles:
        paths.append(saved(obstacle_figure(d, clearance, sensed, subtitle), "obstacle"))
    keys = log.files if hasattr(log, "files") else log
    if obstacles and safety_distance is not None and "safety" in keys and "v_s" in keys:
        paths.append(saved(safety_figure(d, log, obstacles, tuple(psize),
                                         float(safety_distance), blocked, subtitle),
                           "safety"))
    return paths

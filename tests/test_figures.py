"""Tests for drake_mm.analysis.figures: files written, valid PNGs, input checking."""

from __future__ import annotations

import time

import numpy as np
import pytest

from drake_mm.analysis.figures import make_figures

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
BASE = ["stroboscopic", "errors", "platform_commands", "joint_commands",
        "adaptive_parameters"]
PF_EXTRA = ["rho", "speeds"]
OBSTACLES = (
    {"shape": "cylinder", "center": [2.0, 0.6, 0.15], "radius": 0.2, "height": 0.3},
    {"shape": "box", "center": [3.5, -0.8, 0.1], "size": [0.4, 0.3, 0.2], "yaw": 0.4},
)
LIMITS = [1.0, 2.0, 1.5, 1.5, 1.5]


def synthetic_log(n: int = 600, t_end: float = 30.0, na: int = 3, seed: int = 0) -> dict:
    """A platform driving the paper's sine (x = 0.15 t, y = sin(pi t / 17)),
    a 3-link arm with analytic forward kinematics, and plausible signals."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, t_end, n)
    x = 0.15 * t
    y = np.sin(np.pi * t / 17.0) - 0.5
    dx, dy = np.gradient(x, t), np.gradient(y, t)
    psi = np.unwrap(np.arctan2(dy, dx))
    th = np.zeros((n, na))
    th[:, 0] = 0.3 * np.sin(0.2 * t)
    if na > 1:
        th[:, 1] = 0.6065 * (1 - np.exp(-t / 3))
    if na > 2:
        th[:, 2] = -1.2346 * (1 - np.exp(-t / 3))
    q = np.column_stack([x, y, psi, th])

    # arm chain: base on the platform top, shoulder above it, then links
    z_top, a, l0, l1, l2 = 0.277, 0.1, 0.12, 0.3, 0.25
    base = np.column_stack([x + a * np.cos(psi), y + a * np.sin(psi), np.full(n, z_top)])
    shoulder = base + np.array([0.0, 0.0, l0])
    yaw = psi + th[:, 0]
    ang1 = th[:, 1] if na > 1 else np.zeros(n)
    ang2 = ang1 + (th[:, 2] if na > 2 else 0.0)
    fwd = np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(n)])
    up = np.array([0.0, 0.0, 1.0])
    elbow = shoulder + l1 * (np.cos(ang1)[:, None] * fwd + np.sin(ang1)[:, None] * up)
    ee = elbow + l2 * (np.cos(ang2)[:, None] * fwd + np.sin(ang2)[:, None] * up)
    arm_points = np.stack([base, shoulder, elbow, ee], axis=1)

    h = ee
    err0 = np.array([0.3, -0.2, 0.1])
    wobble = 0.003 * np.sin(np.outer(t, [1.3, 1.7, 2.3]) + rng.uniform(0, 6, 3))
    h_tilde = err0 * np.exp(-t / 4.0)[:, None] + wobble
    h_d = h + h_tilde
    v_hd = np.gradient(h_d, t, axis=0)

    u = np.hypot(dx, dy)
    omega = np.gradient(psi, t)
    v = np.column_stack([u, omega, np.gradient(th, t, axis=0)])
    v_c = v + 0.05 * np.exp(-t / 5.0)[:, None]
    v_ref = v_c * 1.1
    chi_true = np.array([0.24, 0.21, 0.005, 0.99, 0.003, 1.05])
    chi_hat = chi_true * (0.7 + 0.3 * (1 - np.exp(-t / 6.0)))[:, None]
    d = np.hypot(x - 2.0, y - 0.6)
    v_obs = np.column_stack([-0.2 * np.exp(-(d / 0.5) ** 2), 0.6 * np.exp(-(d / 0.5) ** 2)])
    rho = np.linalg.norm(h_tilde, axis=1)
    return {
        "t": t, "q": q, "v": v, "h": h, "h_d": h_d, "v_hd": v_hd, "h_tilde": h_tilde,
        "v_c": v_c, "v_ref": v_ref, "v_obs": v_obs, "chi_hat": chi_hat,
        "w": np.full(n, 0.05), "slip": 0.001 * rng.standard_normal(n),
        "rho": rho, "s": np.cumsum(np.r_[0.0, np.linalg.norm(np.diff(h_d, axis=0), axis=1)]),
        "arm_points": arm_points,
    }


def _check_pngs(paths, out_dir, name, expected):
    want = {out_dir / f"{name}_{w}.png" for w in expected}
    assert set(paths) == want
    assert len(paths) == len(expected)
    for p in paths:
        assert p.is_file(), p
        data = p.read_bytes()
        assert data.startswith(PNG_MAGIC), p
        assert len(data) > 8_000, (p, len(data))


@pytest.mark.parametrize("problem", ["point_stabilization", "trajectory_tracking",
                                     "path_following"])
@pytest.mark.parametrize("with_obstacles", [False, True])
def test_all_problems(tmp_path, problem, with_obstacles):
    log = synthetic_log()
    obs = OBSTACLES if with_obstacles else ()
    paths = make_figures(log, tmp_path, "run", problem=problem, obstacles=obs,
                         limits=LIMITS, dpi=60)
    expected = list(BASE)
    if problem == "path_following":
        expected += PF_EXTRA
    if with_obstacles:
        expected.append("obstacle")
    _check_pngs(paths, tmp_path, "run", expected)
    # nothing else written
    assert sorted(tmp_path.iterdir()) == sorted(paths)


def test_npz_roundtrip_and_no_limits(tmp_path):
    log = synthetic_log(n=200)
    # no rho/v_hd/v_obs needed for trajectory tracking without obstacles
    for k in ("rho", "s", "v_obs", "v_hd"):
        log.pop(k)
    np.savez(tmp_path / "log.npz", **log)
    with np.load(tmp_path / "log.npz") as npz:
        paths = make_figures(npz, tmp_path / "figs", "npz", dpi=60, n_snapshots=3)
    _check_pngs(paths, tmp_path / "figs", "npz", BASE)


def test_other_arm_sizes(tmp_path):
    for na in (1, 2):
        log = synthetic_log(n=150, na=na)
        paths = make_figures(log, tmp_path, f"na{na}", dpi=60,
                             limits=[1.0, 2.0] + [1.5] * na)
        _check_pngs(paths, tmp_path, f"na{na}", BASE)


@pytest.mark.parametrize("key", ["t", "q", "v", "h", "h_d", "h_tilde", "v_c", "v_ref",
                                 "chi_hat", "arm_points"])
def test_missing_required_array(tmp_path, key):
    log = synthetic_log(n=50)
    del log[key]
    with pytest.raises(ValueError, match=key):
        make_figures(log, tmp_path, "bad")
    assert not list(tmp_path.glob("*.png"))


def test_conditionally_required(tmp_path):
    log = synthetic_log(n=50)
    del log["rho"]
    make_figures(log, tmp_path, "ok", dpi=40)  # fine for trajectory tracking
    with pytest.raises(ValueError, match="rho"):
        make_figures(log, tmp_path, "bad", problem="path_following")
    log = synthetic_log(n=50)
    del log["v_hd"]
    with pytest.raises(ValueError, match="v_hd"):
        make_figures(log, tmp_path, "bad", problem="path_following")
    log = synthetic_log(n=50)
    del log["v_obs"]
    with pytest.raises(ValueError, match="v_obs"):
        make_figures(log, tmp_path, "bad", obstacles=OBSTACLES)


@pytest.mark.parametrize("key", ["q", "v", "h", "h_d", "v_hd", "h_tilde", "v_c",
                                 "v_ref", "v_obs", "chi_hat", "w", "slip", "rho",
                                 "arm_points"])
def test_mismatched_n(tmp_path, key):
    log = synthetic_log(n=50)
    log[key] = log[key][:-3]
    with pytest.raises(ValueError, match=key):
        make_figures(log, tmp_path, "bad", problem="path_following", obstacles=OBSTACLES)


def test_bad_shapes_and_arguments(tmp_path):
    log = synthetic_log(n=50)
    bad = dict(log, h=log["h"][:, :2])
    with pytest.raises(ValueError, match="'h'"):
        make_figures(bad, tmp_path, "bad")
    bad = dict(log, v_c=log["v_c"][:, :4])
    with pytest.raises(ValueError, match="v_c"):
        make_figures(bad, tmp_path, "bad")
    bad = dict(log, t=log["t"][::-1].copy())
    with pytest.raises(ValueError, match="'t'"):
        make_figures(bad, tmp_path, "bad")
    bad = dict(log, q=np.where(np.arange(50)[:, None] == 3, np.nan, log["q"]))
    with pytest.raises(ValueError, match="'q'"):
        make_figures(bad, tmp_path, "bad")
    with pytest.raises(ValueError, match="limits"):
        make_figures(log, tmp_path, "bad", limits=[1.0, 2.0])
    with pytest.raises(ValueError, match="problem"):
        make_figures(log, tmp_path, "bad", problem="dance")
    with pytest.raises(ValueError, match="obstacles"):
        make_figures(log, tmp_path, "bad", obstacles=[{"shape": "cone", "center": [0, 0, 0]}])
    with pytest.raises(ValueError, match="obstacles"):
        make_figures(log, tmp_path, "bad", obstacles=[{"shape": "box", "center": [0, 0, 0]}])
    assert not list(tmp_path.glob("*.png"))


def test_speed_n6000(tmp_path):
    """The full set (8 figures) for N = 6000 must take < 4 s.  One retry
    absorbs a load spike from other processes on a shared machine."""
    log = synthetic_log(n=6000, t_end=60.0)
    make_figures(log, tmp_path, "warm", problem="path_following", dpi=40)  # warm caches
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        paths = make_figures(log, tmp_path, "big", problem="path_following",
                             obstacles=OBSTACLES, limits=LIMITS)
        times.append(time.perf_counter() - t0)
        assert len(paths) == 8
        if times[-1] < 4.0:
            break
    assert min(times) < 4.0, f"make_figures took {times} s for N = 6000"

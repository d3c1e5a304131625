"""Tests for drake_mm.analysis.figures: files written, valid PNGs, input checking."""

from __future__ import annotations

import math
import re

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


def test_a_long_log_gives_the_full_set(tmp_path):
    """N = 6000 samples (60 s at 10 ms): all 8 figures of path following with an obstacle.
    (Their cost is measured by benchmarks/figures_speed.py, not here.)"""
    log = synthetic_log(n=6000, t_end=60.0)
    paths = make_figures(log, tmp_path, "big", problem="path_following",
                         obstacles=OBSTACLES, limits=LIMITS, dpi=40)
    assert len(paths) == 8 and all(p.stat().st_size > 1000 for p in paths)


# --------------------------------------------------------------------------
# readable figures: units on every axis, no label on another
# --------------------------------------------------------------------------
def _drawn_texts(fig):
    """(kind, text, window extent) of the axis labels, the tick labels drawn (inside
    the view interval) and the titles of every axes of a drawn figure."""
    renderer = fig.canvas.get_renderer()
    out = []
    for ax in fig.axes:
        for axis in [ax.xaxis, ax.yaxis] + ([ax.zaxis] if hasattr(ax, "zaxis") else []):
            if axis.label.get_visible() and axis.label.get_text():
                out.append(("label", axis.label.get_text(),
                            axis.label.get_window_extent(renderer)))
            lo, hi = sorted(axis.get_view_interval())
            for tick in axis.majorTicks:  # 3-D axes place these labels when drawn
                text = tick.label1
                if tick.get_visible() and text.get_visible() and text.get_text() \
                        and lo <= tick.get_loc() <= hi:
                    out.append(("tick", text.get_text(), text.get_window_extent(renderer)))
        if ax.title.get_text():
            out.append(("title", ax.title.get_text(), ax.title.get_window_extent(renderer)))
    return out


def _overlaps(fig):
    fig.canvas.draw()
    texts = _drawn_texts(fig)
    return [(a[1], b[1]) for i, a in enumerate(texts) for b in texts[i + 1:]
            if not (a[0] == b[0] == "tick") and a[2].overlaps(b[2])]


@pytest.fixture
def drawn_figures(monkeypatch):
    """Every figure make_figures saves, drawn: name -> (overlapping text pairs, axis
    labels)."""
    from drake_mm.analysis.figures import canvas

    seen = {}

    def checked_save(fig, path, dpi):  # drawn and checked, not written (faster)
        pairs = _overlaps(fig)
        seen[path.name] = (pairs, [t[1] for t in _drawn_texts(fig) if t[0] == "label"])
        fig.clear()
        return path

    monkeypatch.setattr(canvas, "save", checked_save)
    return seen


def test_the_overlap_check_catches_the_3d_label_on_a_tick_label(tmp_path, monkeypatch):
    # The 3-D "x [m]" label of the 60 s run, with no pad, sits on the middle tick
    # label: the check must see it (the figure moves it out).
    from drake_mm.analysis.figures import canvas

    found = {}

    def default_pad(fig, path, dpi):
        if path.name.endswith("_stroboscopic.png"):
            found["moved out"] = _overlaps(fig)
            fig.axes[0].xaxis.labelpad = 0.0
            found["default"] = _overlaps(fig)
        fig.clear()
        return path

    monkeypatch.setattr(canvas, "save", default_pad)
    make_figures(synthetic_log(n=300, t_end=60.0), tmp_path, "pad", dpi=60)
    assert found["moved out"] == []
    assert any("x [m]" in pair for pair in found["default"])


def test_every_axis_has_units_and_no_label_overlaps(tmp_path, drawn_figures):
    # The paper's 60 s trajectory (x from 0 to 9 m): the long, narrow layout; path
    # following with an obstacle draws all eight figures.
    make_figures(synthetic_log(n=600, t_end=60.0), tmp_path, "run", problem="path_following",
                 obstacles=OBSTACLES, limits=LIMITS, dpi=60)
    # 8 s of it: a compact run, the side-by-side stroboscopic layout.
    make_figures(synthetic_log(n=200, t_end=8.0), tmp_path, "short",
                 problem="point_stabilization", dpi=60)
    assert len(drawn_figures) == 8 + 5
    for name, (pairs, labels) in drawn_figures.items():
        assert pairs == [], f"{name}: overlapping texts {pairs}"
        for label in labels:
            assert re.search(r"\[[^\]-][^\]]*\]$", label), f"{name}: axis {label!r} has no unit"
    # docs/usage.md, log.npz table: chi_hat is (s, s, m·s/rad², 1, s/m, 1).
    _, labels = drawn_figures["run_adaptive_parameters.png"]
    units = [re.search(r"\[(.*)\]$", lab).group(1) for lab in labels if "chi" in lab]
    assert units == ["s", "s", "m·s/rad²", "1", "s/m", "1"]


# --------------------------------------------------------------------------
# the clearance: one quantity in summary.json and in the obstacle figure
# --------------------------------------------------------------------------
def _passing_log(n=301):
    """The platform (the model's 0.508 x 0.497 m box, z 0 to 0.274) drives along y = 0,
    heading +x, from x = 0 to 3 m."""
    log = synthetic_log(n=n, t_end=30.0)
    x = np.linspace(0.0, 3.0, n)
    log["q"][:, 0], log["q"][:, 1], log["q"][:, 2] = x, 0.0, 0.0
    return log


#: Tolerance (m) of Drake's box-cylinder distances (FCL's GJK; measured: up to 4e-6 m
#: off the hand value where a corner is nearest, 3e-7 m face to side).
GJK = 1e-5


def _hand_clearance(x, c=(2.0, 0.6), r=0.2):
    """Distance from the box [x - 0.254, x + 0.254] x [-0.2485, 0.2485] to a circle:
    the point of the box nearest the centre, then minus the radius (the heights
    overlap, so the distance is planar)."""
    px = np.clip(c[0], x - 0.254, x + 0.254)
    py = np.clip(c[1], -0.2485, 0.2485)
    return np.hypot(c[0] - px, c[1] - py) - r


def test_platform_clearance_against_hand_geometry():
    from drake_mm.analysis.metrics import platform_clearance
    from drake_mm.robot.kinematics import MobileManipulatorKinematics
    from drake_mm.schema import Obstacle

    log = _passing_log()
    shapes = MobileManipulatorKinematics().platform_collision_shapes()
    obstacle = Obstacle("cylinder", [2.0, 0.6], radius=0.2, height=0.25)
    c = platform_clearance(log["q"], shapes, [obstacle])
    np.testing.assert_allclose(c, _hand_clearance(log["q"][:, 0]), atol=GJK)
    assert c.min() == pytest.approx(0.6 - 0.2485 - 0.2, abs=GJK)   # 0.1515 m, alongside
    # Turned by 90 degrees the box is 0.508 wide across y: 0.6 - 0.254 - 0.2 at x = 2.
    q = np.array([[2.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0]])
    assert platform_clearance(q, shapes, [obstacle])[0] == pytest.approx(0.146, abs=GJK)
    # Over it: negative, the depth of the overlap (0.2 + 0.2485 - 0.3).
    q = np.array([[2.0, 0.3, 0.0, 0.0, 0.0, 0.0]])
    assert platform_clearance(q, shapes, [obstacle])[0] == pytest.approx(-0.1485, abs=GJK)
    # A box obstacle, corner to corner: (2.454, 0.4485) to the box's corner (2.6, 0.6)
    # of a 0.4 m square at (2.8, 0.8).
    box = Obstacle("box", [2.8, 0.8], size=[0.4, 0.4], height=0.25)
    q = np.array([[2.2, 0.2, 0.0, 0.0, 0.0, 0.0]])
    assert platform_clearance(q, shapes, [box])[0] == pytest.approx(
        math.hypot(2.6 - 2.454, 0.6 - 0.4485), abs=GJK)
    assert np.all(np.isinf(platform_clearance(q, shapes, [])))
    with pytest.raises(ValueError, match="platform_shapes is empty"):
        platform_clearance(q, [], [box])


def test_summary_and_obstacle_figure_show_the_same_clearance(tmp_path, monkeypatch):
    from drake_mm.analysis.figures import canvas
    from drake_mm.analysis.metrics import compute_metrics
    from drake_mm.schema import Obstacle, Scenario

    log = _passing_log()
    log["scaling_count"] = np.zeros(len(log["t"]))
    log["damped_count"] = np.zeros(len(log["t"]))
    log["firmware_limits"] = np.array([1.2, 5.2, 1.5, 1.5, 1.5])
    sc = Scenario()
    sc.obstacles = [Obstacle("cylinder", [2.0, 0.6], radius=0.2, height=0.25)]
    hand = _hand_clearance(log["q"][:, 0])
    metrics = compute_metrics(log, sc)   # the clearance from the model's geometry
    assert metrics["min_clearance_m"] == pytest.approx(hand.min(), abs=GJK)
    drawn = {}

    def keep_lines(fig, path, dpi):
        if path.name.endswith("_obstacle.png"):
            drawn.update({ln.get_label(): ln.get_ydata() for ln in fig.axes[0].lines})
        fig.clear()
        return path

    monkeypatch.setattr(canvas, "save", keep_lines)
    make_figures(log, tmp_path, "clear", obstacles=[o.drawing() for o in sc.obstacles],
                 dpi=40)
    (curve,) = [y for label, y in drawn.items() if label.startswith("clearance")]
    np.testing.assert_allclose(curve, hand, atol=GJK)
    (minimum,) = [label for label in drawn if label.startswith("minimum")]
    shown = float(re.search(r"minimum ([0-9.]+) m", minimum).group(1))
    assert shown == pytest.approx(hand.min(), abs=1e-3)   # printed to the millimetre


def test_bad_clearance_is_refused(tmp_path):
    log = synthetic_log(n=50)
    with pytest.raises(ValueError, match="clearance must have one value per sample"):
        make_figures(log, tmp_path, "bad", obstacles=OBSTACLES, clearance=np.zeros(49))
    with pytest.raises(ValueError, match="clearance contains NaN"):
        make_figures(log, tmp_path, "bad", obstacles=OBSTACLES, clearance=np.full(50, np.nan))
    with pytest.raises(ValueError, match="'d'"):
        make_figures(dict(log, d=np.zeros(10)), tmp_path, "bad", obstacles=OBSTACLES)


def test_chi_hat_panels_draw_the_bound_faces_the_estimate_came_near(tmp_path, monkeypatch):
    from drake_mm.analysis.figures import canvas

    log = synthetic_log(n=300, t_end=30.0)
    chi = log["chi_hat"]
    # chi_1: its upper face at its maximum (reached); chi_2: a face far above (not drawn);
    # chi_3..6 unbounded (inf).
    upper = np.full(6, np.inf)
    upper[0], upper[1] = chi[:, 0].max(), chi[:, 1].max() + 100 * np.ptp(chi[:, 1]) + 1.0
    lower = -upper
    faces = {}

    def record(fig, path, dpi):
        if path.name.endswith("_adaptive_parameters.png"):
            for j, ax in enumerate(fig.axes[:6]):
                faces[j] = [line.get_ydata()[0] for line in ax.get_lines()
                            if line.get_linestyle() == "--"]
        fig.clear()
        return path

    monkeypatch.setattr(canvas, "save", record)
    make_figures(log, tmp_path, "b", dpi=40, chi_bounds=(lower, upper))
    assert faces[0] == [pytest.approx(upper[0])]
    assert all(faces[j] == [] for j in range(1, 6))
    with pytest.raises(ValueError, match="chi_bounds must be"):
        make_figures(log, tmp_path, "b", dpi=40, chi_bounds=(lower[:3], upper[:3]))
    with pytest.raises(ValueError, match="chi_bounds must be"):
        make_figures(log, tmp_path, "b", dpi=40, chi_bounds=(upper, lower))


def test_chi_hat_panels_draw_the_identified_chi_inside_their_range(tmp_path, monkeypatch):
    from drake_mm.analysis.figures import canvas

    log = synthetic_log(n=300, t_end=30.0)
    chi = log["chi_hat"]
    # the identified value far outside the estimate's range: the panel must widen to show it
    chi_true = chi[-1] + 10.0 * (np.ptp(chi, axis=0) + 1.0)
    seen = {}

    def record(fig, path, dpi):
        if path.name.endswith("_adaptive_parameters.png"):
            for j, ax in enumerate(fig.axes[:6]):
                dotted = [line.get_ydata()[0] for line in ax.get_lines()
                          if line.get_linestyle() == ":"]
                seen[j] = (dotted, ax.get_ylim())
        fig.clear()
        return path

    monkeypatch.setattr(canvas, "save", record)
    make_figures(log, tmp_path, "c", dpi=40, chi_true=chi_true)
    for j in range(6):
        dotted, (lo, hi) = seen[j]
        assert dotted == [pytest.approx(chi_true[j])]
        assert lo < chi_true[j] < hi and lo <= chi[:, j].min() and chi[:, j].max() <= hi
    with pytest.raises(ValueError, match="chi_true must be 6 finite values"):
        make_figures(log, tmp_path, "c", dpi=40, chi_true=chi_true[:5])
    with pytest.raises(ValueError, match="chi_true must be 6 finite values"):
        make_figures(log, tmp_path, "c", dpi=40, chi_true=np.full(6, np.nan))


# --------------------------------------------------------------------------
# readable figures: time labels, the 3-D box, subtitles, log error axes
# --------------------------------------------------------------------------
def _point_stabilization_log(n=300, t_end=90.0):
    """The paper's point stabilisation in shape: the platform curves from (0, -0.5) to
    (1.8, -1.45) while the end effector's error falls from 2.9 m to 0.1 mm."""
    log = synthetic_log(n=n, t_end=t_end)
    s = 1.0 - np.exp(-log["t"] / 15.0)
    log["q"][:, 0], log["q"][:, 1] = 1.8 * s, -0.5 - 0.95 * s ** 1.5
    log["q"][:, 2] = np.arctan2(np.gradient(log["q"][:, 1]), np.gradient(log["q"][:, 0]) + 1e-12)
    shift = log["q"][:, None, :2] - log["arm_points"][:, :1, :2]
    log["arm_points"][:, :, :2] += shift + 0.1
    log["h"] = log["arm_points"][:, -1]
    e0 = np.array([2.5, -1.5, 0.06])
    log["h_tilde"] = e0 * np.exp(-log["t"] / (t_end / (np.log(2912.0 / 0.1))))[:, None]
    log["h_d"] = log["h"] + log["h_tilde"]
    return log


STROBOSCOPIC_CASES = {   # name -> (log, make_figures keywords)
    "sine_60s": (lambda: synthetic_log(n=600, t_end=60.0), dict(obstacles=OBSTACLES)),
    "sine_8s": (lambda: synthetic_log(n=200, t_end=8.0), {}),
    "point": (_point_stabilization_log, dict(problem="point_stabilization")),
}


@pytest.fixture
def kept_figures(monkeypatch):
    """Every figure make_figures makes, drawn and kept (not written): file name -> the
    Figure."""
    from drake_mm.analysis.figures import canvas

    kept = {}

    def keep(fig, path, dpi):
        fig.canvas.draw()
        kept[path.name] = fig
        return path

    monkeypatch.setattr(canvas, "save", keep)
    return kept


TIME_LABEL = re.compile(r"^\d+ s$")


def _touches_the_drawing(ax, box):
    """What of ``ax``'s drawing (its patches, lines and markers except the labels'
    leader lines, its legend, its other texts) the display-space ``box`` touches."""
    from matplotlib.path import Path as MplPath

    hits = []
    for patch in ax.patches:
        if patch.get_transform().transform_path(patch.get_path()).intersects_bbox(box):
            hits.append(f"patch {patch}")
    for line in ax.lines:
        if line.get_gid() == "leader":
            continue
        xy = line.get_transform().transform(line.get_xydata())
        if len(xy) > 1 and line.get_linestyle() not in ("None", ""):
            if MplPath(xy).intersects_bbox(box, filled=False):
                hits.append(f"line {line.get_label()}")
        if line.get_marker() not in (None, "None", ""):
            r = 0.5 * line.get_markersize() * ax.figure.dpi / 72
            inside = ((xy[:, 0] > box.x0 - r) & (xy[:, 0] < box.x1 + r)
                      & (xy[:, 1] > box.y0 - r) & (xy[:, 1] < box.y1 + r))
            if inside.any():
                hits.append(f"marker {line.get_label()}")
    legend = ax.get_legend()
    if legend is not None and legend.get_window_extent().overlaps(box):
        hits.append("legend")
    return hits


def test_the_drawing_check_sees_a_label_on_a_platform(tmp_path, kept_figures):
    # A label 4 points right of and 11 below the platform's centre, on its box: the
    # check must report it.
    make_figures(synthetic_log(n=200, t_end=8.0), tmp_path, "old", dpi=60)
    fig = kept_figures["old_stroboscopic.png"]
    top = fig.axes[1]
    x, y = top.patches[3].get_path().vertices.mean(axis=0)   # a platform's corners
    x, y = top.patches[3].get_patch_transform().transform((x, y))
    old = top.annotate("3 s", (x, y), textcoords="offset points", xytext=(4, -11),
                       fontsize=7)
    fig.canvas.draw()
    assert _touches_the_drawing(top, old.get_window_extent())


@pytest.mark.parametrize("case", sorted(STROBOSCOPIC_CASES))
def test_time_labels_are_clear_of_the_drawing(tmp_path, kept_figures, case):
    make_log, kwargs = STROBOSCOPIC_CASES[case]
    make_figures(make_log(), tmp_path, case, dpi=60, **kwargs)
    fig = kept_figures[f"{case}_stroboscopic.png"]
    top = fig.axes[1]
    frame = top.get_window_extent()
    labels = [t for t in top.texts if TIME_LABEL.match(t.get_text())]
    assert len(labels) == 8
    boxes = [label.get_window_extent() for label in labels]
    for label, box in zip(labels, boxes):
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1, label.get_text()
        assert frame.y0 <= box.y0 and box.y1 <= frame.y1, label.get_text()
        assert _touches_the_drawing(top, box) == [], label.get_text()
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b)
    # Each label is nearer its own platform than any other platform (the snapshots
    # are in time order, so the label's snapshot is the i-th platform box).
    platforms = [p for p in top.patches if p.get_path().vertices.shape[0] >= 4][:8]
    centres = np.array([p.get_transform().transform(p.get_path().vertices[:4]).mean(axis=0)
                        for p in platforms])
    for i, box in enumerate(boxes):
        d = np.hypot(*(centres - [box.x0 + box.width / 2, box.y0 + box.height / 2]).T)
        assert np.argmin(d) == i or d[i] < 1.6 * d.min(), (labels[i].get_text(), d)


def _projected_box(ax):
    """Display-space bounding box of the 3-D axes' box (its 8 corners, projected)."""
    from mpl_toolkits.mplot3d import proj3d

    lims = [ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()]
    corners = np.array([[x, y, z] for x in lims[0] for y in lims[1] for z in lims[2]])
    px, py, _ = proj3d.proj_transform(*corners.T, ax.get_proj())
    xy = ax.transData.transform(np.column_stack([px, py]))
    return xy.min(axis=0), xy.max(axis=0)


@pytest.mark.parametrize("case", sorted(STROBOSCOPIC_CASES))
def test_the_3d_panel_has_a_sensible_aspect(tmp_path, kept_figures, case):
    from drake_mm.analysis.figures.stroboscopic import MIN_FLOOR_RATIO, MIN_HEIGHT_RATIO

    make_log, kwargs = STROBOSCOPIC_CASES[case]
    make_figures(make_log(), tmp_path, case, dpi=60, **kwargs)
    fig = kept_figures[f"{case}_stroboscopic.png"]
    ax = fig.axes[0]
    assert ax.name == "3d"
    bx, by, bz = ax.get_box_aspect()
    assert min(bx, by) >= MIN_FLOOR_RATIO * max(bx, by) * (1 - 1e-9)
    assert bz >= MIN_HEIGHT_RATIO * max(bx, by) * (1 - 1e-9)
    # x and y at one scale (the floor is not distorted); z stretched only as the
    # panel's title says.
    sx, sy, sz = (np.ptp(lim) for lim in (ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()))
    assert bx / sx == pytest.approx(by / sy, rel=1e-9)
    stretch = (bz / sz) / (bx / sx)
    said = re.search(r"height ×([0-9.]+)", ax.get_title())
    if stretch > 1.05:
        assert said and float(said.group(1)) == pytest.approx(stretch, abs=0.051)
    else:
        assert stretch == pytest.approx(1.0, abs=0.05) and not said
    # Drawn: not a strip (at most 3 times as wide as high), inside the figure, and
    # filling at least half of its panel's width.
    lo, hi = _projected_box(ax)
    width, height = hi - lo
    assert width / height <= 3.0, (width, height)
    figure_box = fig.bbox
    assert lo[0] >= figure_box.x0 - 1 and hi[0] <= figure_box.x1 + 1
    assert lo[1] >= figure_box.y0 - 1 and hi[1] <= figure_box.y1 + 1
    assert width >= 0.5 * ax.get_position().width * figure_box.width


def test_subtitles_name_the_problem_and_the_obstacle_avoidance(tmp_path, kept_figures):
    from drake_mm.analysis.figures import problem_title

    log = synthetic_log(n=200, t_end=20.0)
    make_figures(log, tmp_path, "obs", obstacles=OBSTACLES, dpi=40)
    make_figures(log, tmp_path, "free", dpi=40)
    make_figures(log, tmp_path, "path", problem="path_following", obstacles=OBSTACLES,
                 dpi=40)
    titles = {name: fig.get_suptitle() for name, fig in kept_figures.items()}
    for name, title in titles.items():
        want = {"obs": "trajectory tracking with obstacle avoidance",
                "free": "trajectory tracking",
                "path": "path following with obstacle avoidance"}[name.split("_")[0]]
        assert title.endswith(f" — {want}"), (name, title)
    assert problem_title("point_stabilization") == "point stabilization"


def _norm_axes(fig):
    (ax,) = [a for a in fig.axes if a.get_ylabel() == "norm [mm]"]
    return ax


def test_an_error_spanning_decades_is_on_a_log_axis_its_end_visible(tmp_path, kept_figures):
    log = _point_stabilization_log()
    make_figures(log, tmp_path, "point", problem="point_stabilization", dpi=60)
    ax = _norm_axes(kept_figures["point_errors.png"])
    norm = 1e3 * np.linalg.norm(log["h_tilde"], axis=1)
    assert norm[-1] == pytest.approx(0.1, rel=0.05) and norm.max() > 2500
    assert ax.get_yscale() == "log"
    # The final 0.1 mm and the 2.9 m peak both well inside the axis: the final value
    # at least a tenth of the axis height above its bottom.
    frame = ax.get_window_extent()
    _, y_end = ax.transData.transform((log["t"][-1], norm[-1]))
    _, y_peak = ax.transData.transform((log["t"][0], norm.max()))
    assert frame.y0 + 0.1 * frame.height <= y_end and y_peak <= frame.y1
    assert "final error 0.100 mm" in ax.get_title()
    # An error that stays within a decade and a half: linear, from zero.
    calm = synthetic_log(n=200)
    calm["h_tilde"] = np.tile([0.004, 0.002, 0.001], (200, 1)) * (1 + 0.5 * np.sin(
        calm["t"]))[:, None]
    make_figures(calm, tmp_path, "calm", dpi=60)
    ax = _norm_axes(kept_figures["calm_errors.png"])
    assert ax.get_yscale() == "linear" and ax.get_ylim()[0] == 0.0

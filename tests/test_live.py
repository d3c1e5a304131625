"""Live runs (``drake-mm live``): a scripted run without a browser, the script's replay,
the page's controls through a real Meshcat, and bad input.

The scripted run: the end effector held at its start, an obstacle dropped ahead at
0.5 s, the point target moved at 2 s and at 6 s (the second one within reach only beside
the obstacle).  Checked against the script's numbers and hand geometry: h_d is the
script's target from the first controller sample after each move, the end effector is
within 10 mm of it 4 s after each move, the obstacle stands where "1 m ahead of the
platform's front" puts it at the platform's logged pose, and the clearance of the
platform's 0.508 x 0.497 m box to that circle, at every logged pose, stays positive
though it comes within the safety layer's influence distance.
"""

import json
import math
import re
import socket
import urllib.request

import numpy as np
import pytest
import yaml

from drake_mm.cli import main
from drake_mm.live.controls import (
    BUTTONS,
    SLIDERS,
    Script,
    ScriptError,
    ScriptEvent,
    script_from_yaml,
    script_text,
)
from drake_mm.live.interactions import MeshcatInteractions, ScriptedInteractions

# Hand values: the platform's box (docs/usage.md, SPEC: 0.508 x 0.497 m, centred on the
# reference point) and the dropped obstacle (a cylinder of radius 0.15 m whose near side
# is 1 m ahead of the platform's front).
HALF_LENGTH, HALF_WIDTH = 0.508 / 2, 0.497 / 2
RADIUS, AHEAD = 0.15, 1.0
INFLUENCE = 0.3          # safety.influence_distance's default

SCENARIO = """\
name: live_point
description: "Live: point targets moved by a script, an obstacle dropped ahead"
duration: 10.0
initial_q: [0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346]
reference:
  problem: point_stabilization
  target: [0.43, 0.0, 0.49]
controller:
  K: [2.0, 2.0, 2.0]
  L_K: [0.5, 0.5, 0.5]
  W: [1.0, 1.0, 1.0, 1.0, 1.0]
  period: 0.01
compensator: {mode: adaptive, initial_error: 0.3}
log_period: 0.02
"""

SCRIPT = """\
events:
  - {t: 0.5, press: drop_obstacle}
  - {t: 2.0, set: target_x, value: 0.9}
  - {t: 6.0, set: target_x, value: 1.2}
"""
TARGETS = [(0.0, [0.43, 0.0, 0.49]), (2.0, [0.9, 0.0, 0.49]), (6.0, [1.2, 0.0, 0.49])]


def _live(tmp_path, script_text_, *extra, name="run"):
    scenario = tmp_path / "live_point.yaml"
    scenario.write_text(SCENARIO)
    script = tmp_path / f"{name}.yaml"
    script.write_text(script_text_)
    out = tmp_path / name
    status = main(["live", str(scenario), "--script", str(script), "--headless",
                   "--out", str(out), "-q", *extra])
    folder = out / "live_point_live"
    return status, folder


@pytest.fixture(scope="module")
def scripted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("live")
    status, folder = _live(tmp, SCRIPT)
    return status, folder, json.loads((folder / "summary.json").read_text()), \
        dict(np.load(folder / "log.npz"))


def _box_circle_distance(q, center, radius):
    """Distance from the platform's box at pose q (x, y, psi) to a circle (hand
    geometry: the circle's centre in the platform's frame against the rectangle)."""
    x, y, psi = q[:3]
    dx, dy = center[0] - x, center[1] - y
    bx = math.cos(psi) * dx + math.sin(psi) * dy
    by = -math.sin(psi) * dx + math.cos(psi) * dy
    ox, oy = abs(bx) - HALF_LENGTH, abs(by) - HALF_WIDTH
    outside = math.hypot(max(ox, 0.0), max(oy, 0.0))
    return (outside if outside > 0 else max(ox, oy)) - radius


def test_the_scripted_run_is_whole_and_live(scripted):
    status, folder, summary, log = scripted
    assert status == 0
    assert summary["complete"] is True and summary["live"] is True
    assert summary["live_run"]["ended_by"] == "its duration (10 s)"
    assert summary["collisions"] == [] and summary["blocked"] is None
    # Every sample of 10 s at 0.02 s, every logged signal finite.
    assert len(log["t"]) == 501 and log["t"][-1] == pytest.approx(10.0)
    for name in ("q", "h", "h_d", "v_ref", "chi_hat"):
        assert np.isfinite(log[name]).all(), name
    for png in ("errors", "stroboscopic", "obstacle"):
        assert (folder / f"live_point_live_{png}.png").stat().st_size > 0
    # The interactions as they took effect, after the state at t = 0.
    moves = [(e["t"], e.get("set") or e.get("press"), e.get("value"))
             for e in summary["interactions"] if e["t"] > 0]
    assert moves == [(0.5, "drop_obstacle", None),
                     (pytest.approx(2.0, abs=1e-8), "target_x", 0.9),
                     (pytest.approx(6.0, abs=1e-8), "target_x", 1.2)]
    initial = {e["set"]: e["value"] for e in summary["interactions"]
               if e["t"] == 0 and "set" in e}
    assert initial == {"target_x": 0.43, "target_y": 0.0, "target_z": 0.49,
                       "offset_x": 0.0, "offset_y": 0.0, "offset_z": 0.0}


def test_the_end_effector_reaches_each_target_within_10_mm_in_4_s(scripted):
    _, _, _, log = scripted
    t, h, h_d = log["t"], log["h"], log["h_d"]
    for (t_move, target), (t_next, _) in zip(TARGETS, TARGETS[1:] + [(10.0, None)]):
        # h_d is the script's point from the first controller sample after the move.
        held = (t > t_move + 0.011) & (t < t_next)
        np.testing.assert_allclose(h_d[held], np.tile(target, (held.sum(), 1)), atol=1e-12)
        if t_move > 0:
            k = np.searchsorted(t, t_move + 4.0 - 1e-9) - 1   # the last sample by t + 4 s
            assert t[k] <= t_move + 4.0 + 1e-9
            assert np.linalg.norm(h[k] - target) < 0.010, (t_move, h[k])


def test_the_obstacle_dropped_ahead_is_avoided_without_contact(scripted):
    _, _, summary, log = scripted
    [dropped] = summary["dropped_obstacles"]
    assert dropped["t_dropped"] == 0.5 and dropped["t_cleared"] is None
    k = int(np.argmin(np.abs(log["t"] - 0.5)))
    x, y, psi = log["q"][k, :3]
    ahead = HALF_LENGTH + AHEAD + RADIUS
    np.testing.assert_allclose(dropped["position"],
                               [x + ahead * math.cos(psi), y + ahead * math.sin(psi)],
                               atol=1e-3)
    standing = log["t"] >= 0.5
    clearance = np.array([_box_circle_distance(q, dropped["position"], RADIUS)
                          for q in log["q"][standing]])
    # It stood in the way: the platform came within the safety layer's reach of it,
    # and never touched it.
    assert 0.0 < clearance.min() < INFLUENCE
    assert summary["metrics"]["min_clearance_m"] == pytest.approx(clearance.min(), abs=2e-3)
    assert summary["metrics"]["min_clearance_m"] > 0
    assert np.isfinite(log["d"][standing & (log["t"] > 1.0)]).any()   # the sensor saw it


def test_the_record_replays_the_run_exactly(scripted, tmp_path):
    _, folder, _, log = scripted
    record = (folder / "interactions.yaml").read_text()
    status, again = _live(tmp_path, record, "--duration", "3", "--no-figures", name="replay")
    assert status == 0
    log2 = dict(np.load(again / "log.npz"))
    n = len(log2["t"])
    for name in ("q", "h_d", "v_ref", "chi_hat"):
        np.testing.assert_array_equal(log2[name], log[name][:n], err_msg=name)


def test_reset_puts_the_robot_back_and_clear_removes_the_obstacles(tmp_path):
    script = """\
events:
  - {t: 0.1, press: drop_obstacle}
  - {t: 0.6, press: clear_obstacles}
  - {t: 1.0, set: target_x, value: 0.9}
  - {t: 2.0, press: reset}
"""
    status, folder = _live(tmp_path, script, "--duration", "2.5", "--no-figures")
    assert status == 0
    summary = json.loads((folder / "summary.json").read_text())
    log = dict(np.load(folder / "log.npz"))
    [dropped] = summary["dropped_obstacles"]
    assert (dropped["t_dropped"], dropped["t_cleared"]) == (0.1, 0.6)
    t = log["t"]
    # The sensor sees the obstacle while it stands, nothing once it is cleared.
    assert np.isfinite(log["d"][(t > 0.3) & (t < 0.6)]).all()
    assert np.isinf(log["d"][(t > 0.8) & (t < 2.0)]).all()
    # Moving at 2 s (towards x = 0.9), back at the initial pose just after the reset.
    before, after = np.searchsorted(t, 1.99), np.searchsorted(t, 2.0 + 1e-9)
    assert log["q"][before, 0] > 0.05
    np.testing.assert_allclose(log["q"][after, :3], [0.0, 0.0, 0.0], atol=2e-3)


def test_a_script_is_checked_field_by_field():
    assert script_from_yaml("events: []").events == []
    bad = {
        "events: [{t: 1, set: targt_x, value: 1}]": "events[0].set = 'targt_x'",
        "events: [{t: -1, press: stop}]": "events[0].t = -1",
        "events: [{t: 1, press: stop, value: 2}]": "events[0].value",
        "events: [{t: 1, set: target_z, value: 9}]": "events[0].value = 9",
        "events: [{t: 1}]": "events[0]: give either set",
        "events: [{t: 1, press: jump}]": "events[0].press = 'jump'",
        "events: [{t: 1, prss: stop}]": "events[0].prss: unknown key",
        "event: []": "a mapping with one key, events",
    }
    for text, message in bad.items():
        with pytest.raises(ScriptError, match=re.escape(message)):
            script_from_yaml(text, source="s.yaml")


def test_a_script_reads_back_exactly():
    events = [ScriptEvent(t=0.1 + 0.2, set="target_y", value=1 / 3),
              ScriptEvent(t=2.000000001, press="drop_obstacle")]
    assert script_from_yaml(script_text(events)).events == events
    assert yaml.safe_load(script_text([])) == {"events": []}


def test_the_scripted_source_answers_at_each_time():
    initial = {name: 0.0 for name in SLIDERS}
    source = ScriptedInteractions(Script([
        ScriptEvent(t=0.0, press="trajectory"), ScriptEvent(t=1.0, set="target_x", value=2.0),
        ScriptEvent(t=1.5, press="path"), ScriptEvent(t=2.0, press="pause"),
        ScriptEvent(t=2.0, press="resume")]), initial, "point")
    assert source.initial_problem == "trajectory"
    assert source.sliders(0.999)["target_x"] == 0.0 and source.sliders(1.0)["target_x"] == 2.0
    assert source.problem(1.0) == ("trajectory", 0) and source.problem(1.5) == ("path", 1)
    assert source.presses(1.9) == [] and source.presses(2.0) == ["pause", "resume"]
    assert source.presses(5.0) == []


def _inject(meshcat, **message):
    import msgpack

    meshcat._InjectWebsocketMessage(msgpack.packb(message))


def test_the_page_controls_are_read_through_meshcat():
    from pydrake.geometry import Meshcat, MeshcatParams

    meshcat = Meshcat(MeshcatParams(host="localhost"))
    initial = {name: 0.004 for name in SLIDERS}
    source = MeshcatInteractions(meshcat, initial, "point")
    assert set(meshcat.GetButtonNames()) == set(BUTTONS.values())
    assert source.initial["target_x"] == 0.0     # rounded to the slider's 0.01 step
    meshcat.SetSliderValue(SLIDERS["target_y"][0], 1.25)
    assert source.sliders(0.0)["target_y"] == 1.25
    _inject(meshcat, type="button", name=BUTTONS["drop_obstacle"])
    _inject(meshcat, type="button", name=BUTTONS["path"])
    _inject(meshcat, type="button", name=BUTTONS["stop"])
    assert source.presses(0.0) == ["drop_obstacle", "stop"]
    assert source.presses(0.0) == []
    assert source.problem(0.0) == ("path", 1)
    source.remove()
    assert meshcat.GetButtonNames() == []


def test_the_page_loads_nothing_from_the_network():
    from pydrake.geometry import Meshcat, MeshcatParams

    meshcat = Meshcat(MeshcatParams(host="localhost"))
    page = urllib.request.urlopen(meshcat.web_url(), timeout=10).read().decode()
    loaded = re.findall(r"<(?:script|img|iframe)[^>]*\bsrc\s*=\s*[\"']?([^\"' >]+)", page)
    loaded += re.findall(r"<link[^>]*\bhref\s*=\s*[\"']?([^\"' >]+)", page)
    assert loaded, "the page loads its script"
    assert [u for u in loaded if re.match(r"(https?:)?//", u)] == []
    for url in loaded:      # each asset is served by the live server itself
        body = urllib.request.urlopen(f"{meshcat.web_url()}/{url}", timeout=10).read()
        assert len(body) > 1000


def test_a_port_in_use_is_refused_by_name(tmp_path, capsys):
    with socket.socket() as busy:
        busy.bind(("localhost", 0))
        busy.listen()
        port = busy.getsockname()[1]
        status = main(["live", "trajectory_tracking", "--port", str(port), "--out",
                       str(tmp_path)])
    assert status == 2
    assert f"--port {port}: the port is in use" in capsys.readouterr().err
    assert not (tmp_path / "trajectory_tracking_live").exists()


@pytest.mark.parametrize("args, message", [
    (["--script", "missing.yaml", "--headless"], "missing.yaml: cannot read the script"),
    (["--headless"], "--headless needs --script"),
    (["--rate", "-1"], "--rate = -1.0"),
    (["--port", "70000"], "--port = 70000"),
])
def test_bad_arguments_are_refused_by_name(tmp_path, capsys, args, message):
    assert main(["live", "trajectory_tracking", "--out", str(tmp_path), *args]) == 2
    assert message in capsys.readouterr().err


def test_a_scenario_without_the_safety_layer_is_refused(tmp_path, capsys):
    scenario = tmp_path / "off.yaml"
    scenario.write_text(SCENARIO + "safety: {enabled: false}\n")
    script = tmp_path / "s.yaml"
    script.write_text("events: []\n")
    assert main(["live", str(scenario), "--script", str(script), "--headless",
                 "--out", str(tmp_path)]) == 2
    assert "safety.enabled = false: a live run keeps the safety layer on" in \
        capsys.readouterr().err


def test_ctrl_c_ends_a_live_run_and_writes_it_whole(tmp_path):
    import signal
    import subprocess
    import sys

    from oracles import default_signals, wait_for_stderr

    scenario = tmp_path / "live_point.yaml"
    scenario.write_text(SCENARIO)
    script = tmp_path / "s.yaml"
    script.write_text("events: [{t: 0.5, press: drop_obstacle}]\n")
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_mm", "live", str(scenario), "--script", str(script),
         "--headless", "--rate", "1", "--duration", "60", "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=default_signals)
    try:
        wait_for_stderr(proc, "obstacle_0 dropped", 120)   # 0.5 s simulated, in real time
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    folder = tmp_path / "out" / "live_point_live"
    summary = json.loads((folder / "summary.json").read_text())
    ended = summary["live_run"]["ended_by"]
    assert ended.startswith("SIGINT (Ctrl-C) at t = ")
    t_end = float(ended.split("t = ")[1].split(" s")[0])
    assert 0.5 <= t_end < 30 and summary["complete"] is True and summary["signal"] is None
    log = dict(np.load(folder / "log.npz"))
    assert log["t"][-1] == pytest.approx(t_end, abs=0.02)
    assert (folder / "live_point_live_errors.png").stat().st_size > 0
    assert summary["dropped_obstacles"][0]["t_dropped"] == 0.5
    assert "ended by SIGINT (Ctrl-C)" in out


def test_the_page_drives_the_loop_pause_resume_drop_stop(tmp_path):
    """A run read from a real Meshcat page whose buttons are clicked as the browser's
    messages arrive (injected into Meshcat at wall times by the source itself, since
    Meshcat is called from the thread that made it): paused, the target moved while
    paused, resumed, an obstacle dropped, stopped."""
    import time

    from pydrake.geometry import Meshcat, MeshcatParams

    from drake_mm.live.driver import LiveRun
    from drake_mm.live.reference import initial_sliders, live_reference_for
    from drake_mm.pipeline.run import run_scenario
    from drake_mm.pipeline.scenario import load_scenario
    from drake_mm.pipeline.validation import kinematics_for

    class Browser(MeshcatInteractions):
        """The page's source, with a user clicking at set wall times."""

        def __init__(self, *args):
            super().__init__(*args)
            self.start = time.monotonic()
            self.plan = [(1.0, "pause"), (1.3, 0.6), (1.6, "resume"),
                         (1.9, "drop_obstacle"), (2.4, "stop")]

        def presses(self, t):
            while self.plan and time.monotonic() - self.start >= self.plan[0][0]:
                _, what = self.plan.pop(0)
                if isinstance(what, str):
                    _inject(meshcat, type="button", name=BUTTONS[what])
                else:
                    meshcat.SetSliderValue(SLIDERS["target_x"][0], what)
            return super().presses(t)

    path = tmp_path / "live_point.yaml"
    path.write_text(SCENARIO.replace("duration: 10.0", "duration: 20.0"))
    scenario = load_scenario(path)
    scenario.name = "page"
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    source = Browser(meshcat, initial_sliders(scenario, kinematics_for(scenario.robot)),
                     "point")
    live = LiveRun(scenario, source, live_reference_for(scenario, source), meshcat=meshcat,
                   rate=2.0)
    summary = run_scenario(scenario, tmp_path, figures=False, progress=False, live=live)
    assert summary["complete"] and summary["live_run"]["ended_by"].startswith(
        "the page's stop button at t = ")
    assert summary["live_run"]["paused_s"] >= 0.4
    assert summary["live_run"]["interactive"] is True
    pressed = [e["press"] for e in summary["interactions"] if e.get("press") and e["t"] > 0]
    assert pressed == ["pause", "resume", "drop_obstacle", "stop"]
    moved = [e for e in summary["interactions"] if e.get("set") == "target_x" and e["t"] > 0]
    assert [e["value"] for e in moved] == [0.6]
    t_pause = next(e["t"] for e in summary["interactions"] if e.get("press") == "pause")
    assert moved[0]["t"] > t_pause            # taken at the first sample after the resume
    assert len(summary["dropped_obstacles"]) == 1
    log = dict(np.load(tmp_path / "page" / "log.npz"))
    assert log["h_d"][-1, 0] == 0.6
    assert live.scene.status.startswith("status: point stabilisation | ")
    assert meshcat.HasPath("/live/h_d") and meshcat.HasPath("/live/h_trace")
    assert meshcat.GetButtonNames() == []     # the controls are gone once the run ended


def _reference_outputs(events, t_end, h=(0.0, 0.0, 0.47)):
    """The live reference alone, its h input fixed, simulated to t_end: its outputs."""
    from pydrake.systems.analysis import Simulator

    from drake_mm.live.reference import live_reference_for
    from drake_mm.pipeline.scenario import scenario_from_yaml

    scenario = scenario_from_yaml(SCENARIO)
    source = ScriptedInteractions(Script(events), {name: 0.0 for name in SLIDERS}, "point")
    ref = live_reference_for(scenario, source)
    context = ref.CreateDefaultContext()
    ref.GetInputPort("h").FixValue(context, np.asarray(h))
    Simulator(ref, context).AdvanceTo(t_end)
    return {name: ref.GetOutputPort(name).Eval(context) for name in
            ("h_d", "v_hd", "rho", "s")}, ref.problem(context)


def test_the_trajectory_restarts_when_chosen_and_takes_the_offset():
    # The paper's trajectory h_d(tau) = [0.15 tau, sin(pi tau / 17), 0.47] from the
    # sample at which it was chosen (1 s + the 1 ns sampling offset), shifted.
    out, problem = _reference_outputs([ScriptEvent(t=0.0, set="offset_x", value=0.5),
                                       ScriptEvent(t=0.0, set="offset_z", value=0.05),
                                       ScriptEvent(t=1.0, press="trajectory")], 3.0)
    assert problem == "trajectory"
    tau = 3.0 - (1.0 + 1e-9)
    np.testing.assert_allclose(out["h_d"], [0.5 + 0.15 * tau, math.sin(math.pi * tau / 17),
                                            0.47 + 0.05], atol=1e-12)
    np.testing.assert_allclose(out["v_hd"], [0.15, math.pi / 17 * math.cos(
        math.pi * tau / 17), 0.0], atol=1e-12)
    assert math.isnan(out["rho"][0])


def test_the_path_is_followed_shifted_by_the_offset():
    h = np.array([1.0, 0.2, 0.47])
    out, problem = _reference_outputs([ScriptEvent(t=0.0, set="offset_y", value=0.3),
                                       ScriptEvent(t=0.05, press="path")], 0.2, h=h)
    assert problem == "path"
    p = out["h_d"] - [0.0, 0.3, 0.0]
    # On the paper's path (x = 0.15 s, y = sin(pi s / 17), z = 0.47), the closest point
    # to h - offset: the difference normal to the tangent there.
    s = p[0] / 0.15
    assert p[1] == pytest.approx(math.sin(math.pi * s / 17), abs=1e-9)
    assert p[2] == pytest.approx(0.47, abs=1e-12)
    tangent = np.array([0.15, math.pi / 17 * math.cos(math.pi * s / 17), 0.0])
    assert abs(np.dot(h - out["h_d"], tangent)) < 1e-6
    assert out["rho"][0] == pytest.approx(np.linalg.norm(h - out["h_d"]), abs=1e-12)
    assert out["s"][0] == pytest.approx(s, abs=1e-9)
    # |v_hd| = v_P / (1 + k1 rho) along the tangent (the schema's v_P 0.2, k1 5).
    assert np.linalg.norm(out["v_hd"]) == pytest.approx(0.2 / (1 + 5 * out["rho"][0]),
                                                        rel=1e-9)

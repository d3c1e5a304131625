"""What the live page draws beside the robot and the obstacles (MeshcatVisualizer's).

- h_d: a red ball; the end effector's trace (blue) and the platform's on the floor
  (grey), as in the run's ``meshcat.html`` (:mod:`drake_mm.analysis.viewer`);
- the scanner's rays to what they hit (thin, green; ``/live/scan_rays`` in the page's
  scene tree hides them);
- a status line in the controls panel: the problem in force, the real-time rate, the
  safety layer's state (active constraints, clearance, blocked), the obstacles dropped,
  paused.  Meshcat has no text widget: the line is a button's label, replaced when the
  text changes.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.geometry import Rgba, Sphere
from pydrake.math import RigidTransform

from drake_mm.control.systems.range_sensor import scanner_mount

#: The problems by their button, as the status line names them.
PROBLEM_TEXT = {"point": "point stabilisation", "trajectory": "trajectory tracking",
                "path": "path following"}
#: Most points kept in a trace.
TRACE_POINTS = 20000


class LiveScene:
    """The page's extra drawings of a live run (see the module docstring).

    Parameters
    ----------
    meshcat : the run's Meshcat.
    run : the :class:`~drake_mm.pipeline.simulation.RunDiagram`.
    reference : the run's :class:`~drake_mm.live.reference.LiveReference`.
    period : s of wall time between two updates (at most).
    """

    def __init__(self, meshcat, run, reference, period: float = 0.05):
        self._meshcat, self._run, self._reference = meshcat, run, reference
        self._station = run.station
        self._period = float(period)
        self._last = -math.inf
        self._status, self._status_wall = None, -math.inf
        self._h, self._base = [], []
        sc = self._station.scenario
        self._sensor = self._station.system("range_sensor")
        self._scanner = sc.sensor.model == "scanner"
        if self._scanner:
            self._mount = scanner_mount(sc.sensor, self._station.kinematics)
            self._angles = self._sensor.angles
        meshcat.SetObject("/live/h_d", Sphere(0.03), Rgba(0.9, 0.1, 0.1, 1.0))

    @property
    def status(self) -> str | None:
        """The status line shown last (None before the first)."""
        return self._status

    def _port(self, context, name):
        diagram = self._station.diagram
        return diagram.GetOutputPort(name).Eval(diagram.GetMyContextFromRoot(context))

    def update(self, context, *, rtf: float | None, paused: bool, standing: int,
               force: bool = False) -> None:
        """Redraw from ``context`` (at most every ``period`` of wall time unless
        ``force``)."""
        now = time.monotonic()
        if not force and now - self._last < self._period:
            return
        self._last = now
        mc = self._meshcat
        h, h_d, q = (np.asarray(self._port(context, n)) for n in ("h", "h_d", "q"))
        mc.SetTransform("/live/h_d", RigidTransform(h_d))
        for trace, point in ((self._h, h), (self._base, [q[0], q[1], 0.005])):
            if not trace or np.linalg.norm(np.subtract(point, trace[-1])) > 0.01:
                trace.append(np.array(point, dtype=float))
                del trace[:-TRACE_POINTS]
        if len(self._h) >= 2:
            mc.SetLine("/live/h_trace", np.array(self._h).T, 2.0, Rgba(0.1, 0.3, 0.9, 1.0))
            mc.SetLine("/live/platform_trace", np.array(self._base).T, 2.0,
                       Rgba(0.5, 0.5, 0.5, 1.0))
        if self._scanner:
            self._draw_rays(context, q)
        self._set_status(context, rtf, paused, standing, now)

    def _draw_rays(self, context, q) -> None:
        sensor = self._sensor
        scan = sensor.GetOutputPort("scan").Eval(sensor.GetMyContextFromRoot(context))
        ranges = np.asarray(scan[3:])
        hit = np.isfinite(ranges)
        x, y, psi = q[:3]
        c, s = math.cos(psi), math.sin(psi)
        o = np.array([x + c * self._mount[0] - s * self._mount[1],
                      y + s * self._mount[0] + c * self._mount[1], self._mount[2]])
        if not hit.any():
            self._meshcat.Delete("/live/scan_rays")
            return
        a = psi + self._angles[hit]
        ends = np.vstack([o[0] + ranges[hit] * np.cos(a), o[1] + ranges[hit] * np.sin(a),
                          np.full(hit.sum(), o[2])])
        starts = np.repeat(o.reshape(3, 1), ends.shape[1], axis=1)
        self._meshcat.SetLineSegments("/live/scan_rays", starts, ends, 1.0,
                                      Rgba(0.1, 0.7, 0.2, 0.6))

    def status_text(self, context, rtf, paused: bool, standing: int) -> str:
        """The status line: problem, RTF, the safety layer, obstacles, paused."""
        reference = self._reference
        parts = [PROBLEM_TEXT[reference.problem(reference.GetMyContextFromRoot(context))]]
        if rtf is not None:
            parts.append(f"RTF {rtf:.2f}")
        if self._station.scenario.safety.enabled:
            safety = np.asarray(self._port(context, "safety"))
            parts.append("safety: BLOCKED" if safety[4] else
                         f"safety: {int(safety[0])} active, clearance "
                         f"{1e3 * safety[1]:.0f} mm" if math.isfinite(safety[1]) else
                         "safety: clear")
        parts.append(f"{standing} dropped")
        if paused:
            parts.append("PAUSED")
        return "status: " + " | ".join(parts)

    def _set_status(self, context, rtf, paused, standing, now) -> None:
        if now - self._status_wall < 1.0 and not paused:
            return
        text = self.status_text(context, rtf, paused, standing)
        if text == self._status:
            return
        if self._status is not None:
            self._meshcat.DeleteButton(self._status, strict=False)
        self._meshcat.AddButton(text)
        self._status, self._status_wall = text, now

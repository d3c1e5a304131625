"""The one description of a run's log (``log.npz``): name, source port, shape, unit.

The station exports each logged signal as an output port of the same name
(:func:`drake_mm.pipeline.station.build_station`), the run's logger records them,
the figures take their units from here, and the table of ``log.npz`` in
``docs/usage.md`` is :func:`markdown_table` (``python -m drake_mm.analysis.log_schema``
prints it; a test checks the page against it).

The JSON files beside the log (a run's ``summary.json``, ``summary_all.json``; a
sweep's ``result.json``, ``summary.json``; ``fault_table.json``, ``budget.json``) are
standard JSON (RFC 8259: what JavaScript's ``JSON.parse`` and strict parsers read; no
``NaN`` or ``Infinity`` literals).  A value that is not a finite number is written:

- NaN (not defined: e.g. a metric of a run stopped before it had two samples) as
  ``null``;
- +inf / -inf (unbounded: e.g. a clearance with no obstacle, a range with nothing in
  range) as the strings ``"inf"`` / ``"-inf"``, which Python's ``float()`` and numpy
  read back.

``log.npz`` itself keeps IEEE values (``d`` is inf where nothing is in range).
:func:`drake_mm.common.atomic.standard_json` does the conversion.
"""

from __future__ import annotations

import dataclasses

#: Units of the entries of chi_hat = [theta_1 ... theta_6] (platform model, eq. 3).
CHI_UNITS = ("s", "s", "m·s/rad²", "1", "s/m", "1")


@dataclasses.dataclass(frozen=True)
class Signal:
    """One array of ``log.npz``.

    Attributes
    ----------
    name : key in log.npz (and the station's output port, for logged signals).
    source : ``"system.port"`` inside the station, or None for arrays the run adds
        (time, drawing points, constants).
    shape : as printed in the table (N samples, na arm joints).
    unit : SI units, per entry where they differ.
    meaning : one line.
    problems : the motion problems that log it (empty: all).
    safety : logged only with the safety layer on (``safety.enabled``).
    """

    name: str
    source: str | None
    shape: str
    unit: str
    meaning: str
    problems: tuple = ()
    safety: bool = False

    @property
    def system(self) -> str:
        return self.source.split(".")[0]

    @property
    def port(self) -> str:
        return self.source.split(".")[1]

    def logged_in(self, problem: str, safety: bool = True) -> bool:
        return (self.source is not None and (not self.problems or problem in self.problems)
                and (safety or not self.safety))


#: name | source (system.port, "-": added by the run) | shape | unit | meaning [| problems]
#: (problems "safety": logged with the safety layer on, in every problem)
_TABLE = """
t | - | (N,) | s | time
q | mobile_manipulator.q | (N, 3+na) | m, m, rad, rad… | [x, y, ψ, θ1…]; x, y: the platform's reference point (whose velocity is u)
v | mobile_manipulator.v | (N, 2+na) | m/s, rad/s… | [u, ω, θ̇1…] measured
h | mobile_manipulator.h | (N, 3) | m | end-effector position
h_d | reference.h_d | (N, 3) | m | desired end-effector position
v_hd | reference.v_hd | (N, 3) | m/s | desired end-effector velocity
h_tilde | kinematic_controller.h_tilde | (N, 3) | m | h_d − h (at the controller's last sample)
v_c | kinematic_controller.v_c | (N, 2+na) | m/s, rad/s | kinematic controller command (eq. 8)
v_s | safety_layer.v_s | (N, 2+na) | m/s, rad/s | the safety layer's command (ours): v_c, or the closest command to it that keeps every obstacle point beyond the safety distance | safety
safety | safety_layer.status | (N, 6) | –, m, –, –, –, – | safety layer (ours): [active constraints, clearance of the closest obstacle point, corrected samples so far, QP solves so far, blocked, recoveries so far] | safety
v_ref | dynamic_compensator.v_ref | (N, 2+na) | m/s, rad/s | command to the robot after dynamic compensation (eq. 27)
v_ref_demand | dynamic_compensator.v_ref_demand | (N, 2+na) | m/s, rad/s | v_ref before its saturation at the firmware limits (what the limit events count)
v_obs | impedance_filter.v_obs | (N, 2) | m/s, rad/s | [u_obs, ω_obs] (eqs. 10–11)
chi_hat | dynamic_compensator.chi_hat | (N, 6) | CHI | χ̂ = [θ̂1 … θ̂6]
w | kinematic_controller.w | (N,) | – | manipulability √det(J Jᵀ) (eq. 9; J's columns mix units: m and m/rad)
slip | mobile_manipulator.slip | (N,) | m/s | lateral speed of the platform's reference point
d | range_sensor.d | (N,) | m | sensed distance to the closest obstacle (inf: none in range)
alpha | range_sensor.alpha | (N,) | rad | its incidence angle, clockwise from the heading (0: none)
scaling_count | kinematic_controller.scaling_count | (N,) | – | cumulative samples scaled to the limits
damped_count | kinematic_controller.damped_count | (N,) | – | cumulative samples using the damped inverse
rho | reference.rho | (N,) | m | path following only: distance to the path | path_following
s | reference.s | (N,) | – | path following only: path parameter | path_following
arm_points | - | (N, na+1, 3) | m | world positions of the arm joints and h (for drawing)
firmware_limits | - | (2+na,) | m/s, rad/s | the robot's clamp of v_ref
"""


def _parse(table: str) -> tuple:
    signals = []
    for row in table.strip().splitlines():
        name, source, shape, unit_, meaning, *problems = (f.strip() for f in row.split(" | "))
        safety = bool(problems) and problems[0] == "safety"
        signals.append(Signal(name, None if source == "-" else source, shape,
                              ", ".join(CHI_UNITS) if unit_ == "CHI" else unit_, meaning,
                              tuple(problems[0].split(",")) if problems and not safety
                              else (), safety))
    return tuple(signals)


#: Every array of log.npz, in log order.
SIGNALS = _parse(_TABLE)

BY_NAME = {s.name: s for s in SIGNALS}


def logged_signals(problem: str, safety: bool = False) -> list[Signal]:
    """The signals the logger records for a motion problem (with the safety layer on:
    ``safety``), in log order."""
    return [s for s in SIGNALS if s.logged_in(problem, safety)]


def unit(name: str) -> str:
    """The unit text of a log array (e.g. for an axis label)."""
    return BY_NAME[name].unit


def markdown_table() -> str:
    """The table of ``log.npz`` in ``docs/usage.md``."""
    rows = ["| array | shape | units | meaning |", "|---|---|---|---|"]
    for s in SIGNALS:
        rows.append(f"| `{s.name}` | {s.shape} | {s.unit} | {s.meaning} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":  # pragma: no cover
    print(markdown_table(), end="")

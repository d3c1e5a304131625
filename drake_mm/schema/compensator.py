"""The dynamic compensator's section of a scenario (``compensator``, eqs. 27-30): its
modes, the bounds on the estimate chi_hat and the composite adaptation term.

Values marked (ours) are not given by the paper.
"""

import dataclasses

import numpy as np

from drake_mm.common.checks import require_positive
from drake_mm.control.laws.adaptation_bounds import intersect_boxes
from drake_mm.control.laws.platform_model import physical_parameter_box

#: Modes of the dynamic compensator.
MODES = ("adaptive", "fixed", "none")

#: Bounds of chi_hat (CompensatorParams.bound.mode): "off" is the paper's eq. (30).
BOUND_MODES = ("off", "projection")


@dataclasses.dataclass
class AdaptationBound:
    """Bounds on the compensator's estimate chi_hat (ours; both off: the paper's eq. 30).

    Attributes
    ----------
    mode : "off" or "projection": each bounded parameter is kept in the box
        ``|chi_hat_i - chi_hat_i(0)| <= relative * |chi_hat_i(0)|`` by the projection
        of eq. (30) (``chi_hat_dot_i = 0`` while chi_hat_i is on a face of the box and
        eq. 30 points out of it; eq. 30 inside;
        :func:`drake_mm.control.laws.adaptation_bounds.projected_chi_hat_dot`).
    relative : the box's half-width as a fraction of |chi_hat(0)| (ours: 1, i.e.
        chi_hat_i between 0 and twice its initial value).
    parameters : which parameters are bounded, numbered as the paper's theta_1 ..
        theta_6 (default: all six); the others follow eq. (30) unbounded.
    physical : the set the model (3) allows, on by default: theta_1, theta_2, theta_4,
        theta_6 > 0, theta_3 and theta_5 with the sign of b (the platform's centre of
        mass ahead of the wheel axle, from the robot's model), every magnitude within
        ``[|chi_hat_i(0)| / factor, factor |chi_hat_i(0)|]``, by the same projection
        (:func:`drake_mm.control.laws.platform_model.physical_parameter_box`).  With
        ``mode: projection`` too, chi_hat is projected onto the intersection.
    factor : > 1, the physical set's factor (ours: 4, so that the fault table's 70 %
        under-estimate, chi_hat_i(0) = 0.3 chi_i, still has chi in the set).
    """

    mode: str = "off"
    relative: float = 1.0
    parameters: list[int] = dataclasses.field(default_factory=lambda: [1, 2, 3, 4, 5, 6])
    physical: bool = True
    factor: float = 4.0

    def validate(self, where: str = "compensator.bound") -> None:
        if self.mode not in BOUND_MODES:
            raise ValueError(f"{where}.mode = {self.mode!r}: allowed {BOUND_MODES}")
        require_positive(self, ("relative",), where)
        bad = [i for i in self.parameters if i not in range(1, 7)]
        if bad or len(set(self.parameters)) != len(self.parameters) or not self.parameters:
            raise ValueError(f"{where}.parameters = {list(self.parameters)}: needs distinct "
                             f"numbers of theta_1 .. theta_6 (1 .. 6), at least one")
        if not (np.isfinite(self.factor) and self.factor > 1.0):
            raise ValueError(f"{where}.factor = {self.factor}: must be > 1")

    def box(self, chi_hat0):
        """(lower, upper) of the projection's box around ``chi_hat0`` (-inf, inf for
        the parameters not bounded)."""
        chi_hat0 = np.asarray(chi_hat0, dtype=float)
        half = np.full(chi_hat0.shape, np.inf)
        index = [i - 1 for i in self.parameters]
        half[index] = self.relative * np.abs(chi_hat0[index])
        return chi_hat0 - half, chi_hat0 + half

    def physical_box(self, chi_hat0, b=None):
        """(lower, upper) of the physical set around ``chi_hat0`` (``b``: m, the centre
        of mass ahead of the wheel axle; None: the signs of ``chi_hat0``)."""
        return physical_parameter_box(chi_hat0, self.factor, b)

    def projection_box(self, chi_hat0, b=None):
        """The box the compensator projects onto and the chi_hat figure draws: :meth:`box`
        in mode "projection", :meth:`physical_box` if ``physical``, their intersection
        when both; None when neither."""
        return intersect_boxes(self.box(chi_hat0) if self.mode == "projection" else None,
                               self.physical_box(chi_hat0, b) if self.physical else None)


#: The gains of the composite law (:class:`CompositeAdaptation`).
COMPOSITE_GAINS = ("constant", "least_squares")


@dataclasses.dataclass
class CompositeAdaptation:
    """The prediction-error term of composite adaptation (ours; off: the paper's eq. 30).

    ``chi_hat' = gamma^-1 (Phi^T H v_tilde - Gamma chi_hat - Y_f^T K_e e)`` with ``e``
    the error with which eq. (3)'s model, filtered by ``1 / (tau p + 1)``, predicts the
    references the robot received
    (:mod:`drake_mm.control.laws.composite_adaptation`'s docstring).

    Attributes
    ----------
    enabled : off by default.
    K_e : (2,) weights of the prediction error of the u and omega rows.
    tau : s, the filters' time constant.
    gain : ``"constant"`` (``gamma^-1``, as eq. 30) or ``"least_squares"``: the gain
        ``P(t)``, ``P(0) = gamma^-1``, that decays with the information in the data
        (Slotine & Li 1991, sec. 8.8), so the estimate settles
        (:mod:`drake_mm.control.laws.least_squares_gain`'s docstring).
    forgetting : 1/s, >= 0, the least-squares gain's bounded-gain forgetting (0: none,
        the gain only decays).
    """

    enabled: bool = False
    K_e: list[float] = dataclasses.field(default_factory=lambda: [33.4, 16.7])
    tau: float = 0.2
    gain: str = "constant"
    forgetting: float = 0.0

    def validate(self, where: str = "compensator.composite") -> None:
        val = np.asarray(self.K_e, dtype=float)
        if val.shape != (2,) or not np.all(np.isfinite(val) & (val > 0)):
            raise ValueError(f"{where}.K_e = {self.K_e}: needs 2 finite values > 0")
        require_positive(self, ("tau",), where)
        if self.gain not in COMPOSITE_GAINS:
            raise ValueError(f"{where}.gain = {self.gain!r}: must be one of "
                             f"{', '.join(COMPOSITE_GAINS)}")
        f = float(self.forgetting)
        if not (np.isfinite(f) and f >= 0):
            raise ValueError(f"{where}.forgetting = {self.forgetting}: needs a finite "
                             f"value >= 0")


@dataclasses.dataclass
class CompensatorParams:
    """The dynamic compensator (eqs. 27-30). H is the paper's; the rest ours.

    Attributes
    ----------
    mode : "adaptive" (eq. 30), "fixed" (chi_hat held at its initial value) or
        "none" (v_ref = v_c).
    H : (2,) weights of the update law (paper: diag(33.4, 16.7)).
    K_v, L_v : (2,) gain and saturation of the velocity-error term (eq. 28).
    gamma : (6,) adaptation gains' inverse scale (eq. 30: chi_hat_dot = gamma^-1 ...).
    Gamma : (6,) leakage (sigma-modification) gains.
    initial_error : relative error of the initial chi_hat on the identified chi
        (paper: 30 %): chi_hat(0) = (1 + initial_error * sign_pattern) * chi.
    error_signs : (6,) sign of the error on each parameter (+1 over-, -1 under-estimate).
    bound : bounds on chi_hat (ours; by default the physical set only), see
        :class:`AdaptationBound`.
    anti_windup : v_ref saturates at the robot's firmware limits and the adaptation is
        frozen on the saturated platform channels (ours, default on; False: the paper's
        v_ref, which the firmware clamps).  Either way every sample whose demand is
        beyond the limits is a limit event.
    composite : the prediction-error term of composite adaptation (ours; default off),
        see :class:`CompositeAdaptation`.
    dead_zone : (2,) m/s, rad/s: half-widths of the dead zone through which v_tilde's
        u and omega enter eq. (30) (ours; [0, 0]: the paper's law): no adaptation while
        the velocity error is within the error the model (3) leaves unexplained.
    """

    mode: str = "adaptive"
    H: list[float] = dataclasses.field(default_factory=lambda: [33.4, 16.7])
    K_v: list[float] = dataclasses.field(default_factory=lambda: [10.0, 10.0])
    L_v: list[float] = dataclasses.field(default_factory=lambda: [1.0, 2.0])
    gamma: list[float] = dataclasses.field(default_factory=lambda: [2.0] * 6)
    Gamma: list[float] = dataclasses.field(default_factory=lambda: [1e-3] * 6)
    initial_error: float = 0.3
    error_signs: list[float] = dataclasses.field(
        default_factory=lambda: [1.0, 1.0, 1.0, -1.0, 1.0, -1.0])
    bound: AdaptationBound = dataclasses.field(default_factory=AdaptationBound)
    anti_windup: bool = True
    composite: CompositeAdaptation = dataclasses.field(default_factory=CompositeAdaptation)
    dead_zone: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])

    def validate(self, where: str = "compensator") -> None:
        if self.mode not in MODES:
            raise ValueError(f"{where}.mode = {self.mode!r}: allowed {MODES}")
        self.bound.validate(f"{where}.bound")
        self.composite.validate(f"{where}.composite")
        for name, n in (("H", 2), ("K_v", 2), ("L_v", 2), ("gamma", 6), ("Gamma", 6),
                        ("error_signs", 6), ("dead_zone", 2)):
            val = np.asarray(getattr(self, name), dtype=float)
            if val.shape != (n,) or not np.all(np.isfinite(val)):
                raise ValueError(f"{where}.{name} = {getattr(self, name)}: needs {n} "
                                 "finite values")
            if name in ("H", "K_v", "L_v", "gamma") and not np.all(val > 0):
                raise ValueError(f"{where}.{name} = {val.tolist()}: every entry must be > 0")
            if name in ("Gamma", "dead_zone") and not np.all(val >= 0):
                raise ValueError(f"{where}.{name} = {val.tolist()}: every entry must be >= 0")
        if not (np.isfinite(self.initial_error) and -1 < self.initial_error < 10):
            raise ValueError(f"{where}.initial_error = {self.initial_error}: allowed (-1, 10)")

    def initial_chi_hat(self, chi_true) -> np.ndarray:
        """chi_hat(0) = chi * (1 + initial_error * error_signs)."""
        chi_true = np.asarray(chi_true, dtype=float)
        return chi_true * (1.0 + self.initial_error * np.asarray(self.error_signs, float))

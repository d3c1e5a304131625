"""The adaptive dynamic compensator (paper eqs. 26-30, Fig. 7).

v_ref = Phi(q, v, sigma) chi_hat with sigma = v_c_dot + L_v tanh(L_v^-1 K_v v_tilde),
v_tilde = v_c - v, and the robust update law with sigma-modification
chi_hat_dot = gamma^-1 Phi^T H v_tilde - gamma^-1 Gamma chi_hat; chi_hat is the
block's continuous state.  As in the paper's experiments only the platform is
compensated: the arm channels of v_ref are v_c itself.

The block is described once (:func:`dynamic_compensator_block`, calling the laws of
:mod:`drake_mm.control.laws.compensation`) and built as a LeafSystem or as a C++
SymbolicVectorSystem from the same functions (:mod:`drake_mm.common.law_blocks`).

Input ports
-----------
v_c : (2 + na,) kinematic controller command.
v_c_dot : (2 + na,) its rate (from the kinematic controller's own samples).
v : (2 + na,) measured velocities [u, omega, theta_dot...].
q : (3 + na,) configuration (the platform regressor does not use it; kept so an
    arm model's regressor can).

Output ports
------------
v_ref : (2 + na,) the velocity references sent to the robot.
chi_hat : (6,) the current parameter estimate.

State
-----
Continuous chi_hat (6,), constant in the "fixed" and "none" modes.  With
``compensator.bound.mode: projection`` (ours) the update law is projected onto the box
of :meth:`~drake_mm.schema.AdaptationBound.box` around chi_hat(0).
"""

import numpy as np

from drake_mm.common.law_blocks import LawBlock, Output, build_block
from drake_mm.control.laws.compensation import N_CHI_PLATFORM, PlatformCompensationLaw
from drake_mm.schema import MODES, CompensatorParams


def dynamic_compensator_block(params: CompensatorParams, chi_hat0, na: int) -> LawBlock:
    """The ports and laws of the compensator (eqs. 26-30) for a robot with na arm joints."""
    nv = 2 + na
    chi_hat0 = np.asarray(chi_hat0, dtype=float)
    box = params.bound.projection_box(chi_hat0)
    law = PlatformCompensationLaw(params.H, params.K_v, params.L_v, params.gamma,
                                  params.Gamma, box=box)
    assert chi_hat0.shape == (N_CHI_PLATFORM,) and np.isfinite(chi_hat0).all(), chi_hat0
    assert params.mode in MODES, params.mode

    def v_ref(chi_hat, v_c, v_c_dot, v):
        if params.mode == "none":
            return v_c
        Phi, _ = law.regressor(v_c, v_c_dot, v)                               # eqs. 26, 28
        return np.concatenate([law.v_ref_platform(Phi, chi_hat), v_c[2:]])   # eq. 29

    def dynamics(chi_hat, v_c, v_c_dot, v, q):
        if params.mode != "adaptive":
            return np.zeros(N_CHI_PLATFORM)
        Phi, v_tilde = law.regressor(v_c, v_c_dot, v)
        return law.chi_hat_dot(Phi, v_tilde, chi_hat)         # eq. 30 (+ the bound, ours)

    return LawBlock(
        name="dynamic_compensator",
        inputs={"v_c": nv, "v_c_dot": nv, "v": nv, "q": 3 + na},
        outputs={"v_ref": Output(nv, v_ref, ("v_c", "v_c_dot", "v")),
                 "chi_hat": Output(N_CHI_PLATFORM, lambda chi_hat: chi_hat)},
        initial_state=chi_hat0, dynamics=dynamics)


def make_dynamic_compensator(params: CompensatorParams, chi_hat0, na: int,
                             implementation: str = "symbolic"):
    """The compensator as a system named ``dynamic_compensator`` (see the module docstring).

    ``implementation``: "symbolic" (C++ SymbolicVectorSystem) or "python" (LeafSystem).
    """
    return build_block(dynamic_compensator_block(params, chi_hat0, na), implementation)

"""Theorem 2 checked on a run: V(ṽ, χ̃) of eq. (34) against the bound of eqs. (41)-(43).

From a run's log, with the simulated robot's identified χ (``scenario.chi_true``) and
the platform model's ``M = diag(θ1, θ2)`` (eq. 3 with χ,
:mod:`drake_mm.control.laws.platform_model`)::

    ṽ = v_c - v (platform channels),   χ̃ = χ̂ - χ,
    V = 1/2 ṽᵀ H M ṽ + 1/2 χ̃ᵀ γ χ̃                                   (34)

The proof's constants, for the scenario's diagonal ``H``, ``K_v``, ``γ``, ``Γ``:

- ``P = H diag(θ4, θ6)``, the dissipative part of ``H C`` (``C = [[θ4, -θ3 ω],
  [θ5 ω, θ6]]``; its off-diagonal part is left out of ``P``, as in the proof where the
  skew part of ``C̄`` cancels);
- ``ε1 = μ_MKvP = σ_min(H M K_v) + σ_min(P)``;
- ``ε2 = μ_Γ - ν_Γ / (2 ζ²) - ν_γ / (2 η²)`` with ``μ_Γ = σ_min(Γ)``, ``ν_Γ = σ_max(Γ)``,
  ``ν_γ = σ_max(γ)``;
- ``δ = ν_Γ ζ²/2 ‖χ‖² + ν_γ η²/2 ‖χ̇‖²``.  The simulated robot's χ is constant
  (``χ̇ = 0``), so the η terms vanish as ``η → ∞`` (the choice here); ``ζ = 1``
  (it minimises the ultimate bound ``δ/Λ`` when ``Γ`` is a multiple of I);
- ``β1 = σ_max(H M)/2``, ``β2 = σ_max(γ)/2`` (eq. 42), ``Λ = min(ε1/β1, ε2/β2)``.

Then (43), ``V̇ <= -Λ V + δ``, gives by comparison
``V(t) <= V(0) e^{-Λ t} + (δ/Λ)(1 - e^{-Λ t})``, whose limit ``δ/Λ`` is the ultimate
bound.  The proof linearises ``L_v tanh(L_v⁻¹ K_v ṽ) ≈ K_v ṽ`` (small ṽ) and assumes
the plant is the model (3); the check shows whether the simulated robot, which is not
exactly the model, stays under it.  The theorem needs ``ε2 > 0``: ``Γ`` with a zero
entry (no σ-modification) gives no bound (``ValueError``).
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Theorem2Constants:
    """The constants of eqs. (37)-(43) (see the module docstring)."""

    zeta: float
    epsilon1: float
    epsilon2: float
    delta: float
    beta1: float
    beta2: float
    Lambda: float

    @property
    def ultimate_bound(self) -> float:
        """δ / Λ: the limit of the bound on V."""
        return self.delta / self.Lambda


def theorem2_constants(chi, H, K_v, gamma, Gamma, zeta: float = 1.0) -> Theorem2Constants:
    """Constants of eqs. (41)-(43) for diagonal gains (``χ̇ = 0``, ``η → ∞``).

    Parameters
    ----------
    chi : (6,) the robot's parameters θ1..θ6.
    H, K_v : (2,) diagonals; gamma, Gamma : (6,) diagonals.
    zeta : ζ > 0 of eq. (38).
    """
    chi = np.asarray(chi, float)
    H, K_v = np.asarray(H, float), np.asarray(K_v, float)
    gamma, Gamma = np.asarray(gamma, float), np.asarray(Gamma, float)
    if not zeta > 0:
        raise ValueError(f"zeta = {zeta}: must be > 0")
    M = chi[:2]                                           # M = diag(θ1, θ2)
    P = H * np.array([chi[3], chi[5]])                    # H diag(θ4, θ6)
    eps1 = float(np.min(np.abs(H * M * K_v)) + np.min(np.abs(P)))
    mu_G, nu_G = float(np.min(Gamma)), float(np.max(Gamma))
    eps2 = mu_G - nu_G / (2 * zeta ** 2)
    if not eps2 > 0:
        raise ValueError(f"compensator.Gamma = {Gamma.tolist()} with zeta = {zeta}: "
                         f"epsilon2 = {eps2:.3g} <= 0, Theorem 2 gives no bound")
    delta = nu_G * zeta ** 2 / 2 * float(chi @ chi)
    beta1 = float(np.max(np.abs(H * M))) / 2
    beta2 = float(np.max(gamma)) / 2
    Lam = min(eps1 / beta1, eps2 / beta2)
    return Theorem2Constants(zeta, eps1, eps2, delta, beta1, beta2, Lam)


def lyapunov_V(v_tilde, chi_tilde, chi, H, gamma) -> np.ndarray:
    """V of eq. (34) per sample: ``1/2 ṽᵀ H M ṽ + 1/2 χ̃ᵀ γ χ̃`` (ṽ: (N, 2), χ̃: (N, 6))."""
    v_tilde = np.atleast_2d(np.asarray(v_tilde, float))
    chi_tilde = np.atleast_2d(np.asarray(chi_tilde, float))
    HM = np.asarray(H, float) * np.asarray(chi, float)[:2]
    return 0.5 * np.sum(HM * v_tilde ** 2, axis=1) + \
        0.5 * np.sum(np.asarray(gamma, float) * chi_tilde ** 2, axis=1)  # eq. (34)


def comparison_bound(t, V0: float, c: Theorem2Constants) -> np.ndarray:
    """``V0 e^{-Λ t} + (δ/Λ)(1 - e^{-Λ t})``: the solution of (43) with equality."""
    e = np.exp(-c.Lambda * (np.asarray(t, float) - float(np.asarray(t)[0])))
    return V0 * e + c.ultimate_bound * (1 - e)


def theorem2_check(log: dict, scenario, zeta: float = 1.0) -> dict:
    """V(t), its bound and the constants for a run's log (a dict of arrays).

    Returns a dict: ``t``, ``V``, ``bound`` (arrays), ``constants``
    (:class:`Theorem2Constants`), ``holds`` (V <= bound at every sample) and
    ``max_ratio`` (max V / bound).
    """
    comp = scenario.compensator
    chi = np.asarray(scenario.chi_true, float)
    v_tilde = np.asarray(log["v_c"])[:, :2] - np.asarray(log["v"])[:, :2]   # eq. 26
    chi_tilde = np.asarray(log["chi_hat"]) - chi
    V = lyapunov_V(v_tilde, chi_tilde, chi, comp.H, comp.gamma)
    c = theorem2_constants(chi, comp.H, comp.K_v, comp.gamma, comp.Gamma, zeta)
    t = np.asarray(log["t"], float)
    bound = comparison_bound(t, float(V[0]), c)
    return {"t": t, "V": V, "bound": bound, "constants": c,
            "holds": bool(np.all(V <= bound * (1 + 1e-9))),
            "max_ratio": float(np.max(V / bound))}


def theorem2_figure(check: dict, name: str, path) -> None:
    """V(t), the comparison bound and the ultimate bound δ/Λ (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = check["constants"]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(check["t"], check["V"], lw=1.0, label="V(ṽ, χ̃), eq. (34)")
    ax.semilogy(check["t"], check["bound"], lw=1.0, ls="--",
                label="V(0) exp(-Λt) + (δ/Λ)(1 - exp(-Λt)), eq. (43)")
    ax.axhline(c.ultimate_bound, color="k", lw=0.8, ls=":",
               label=f"ultimate bound δ/Λ = {c.ultimate_bound:.3g}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("V")
    ax.set_title(f"{name}: Theorem 2 (Λ = {c.Lambda:.3g} 1/s, δ = {c.delta:.3g}, "
                 f"ζ = {c.zeta:g})", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

"""One joint's sampled MPC-I loop under a mass error factor: its matrices, poles and stable range.

Computed torque ``τ = M w + h`` makes each joint a double integrator in the nominal case.
With a model error the joint's acceleration is ``α w + d``: ``α`` [1] is the ratio of the
model's inertia to the true one (the mass error factor, 1 when the model is exact), ``d``
[rad/s²] an unknown constant (or slowly varying) disturbance. The plant is held over each
period (zero-order hold, exact for a double integrator), and the law is MPC-I of
:mod:`mpci_codegen.control.joint` with its ``p``-step preview::

    z(k+1)  = z(k) + (θd(k) − θ(k)) Δt                                   Algorithm 1 line 7
    w(k)    = Σ_i k_i (θd(k+i) − θ(k) − iΔt θ̇(k)) + κ z(k+1)             (33), (62)
    θ(k+1)  = θ(k) + Δt θ̇(k) + Δt²/2 (α w(k) + d)
    θ̇(k+1) = θ̇(k) + Δt (α w(k) + d)

With the state ``x = (θ [rad], θ̇ [rad/s], z [rad·s])`` and the preview
``r = (θd(k), θd(k+1), …, θd(k+p))`` [rad] this is ``x(k+1) = Φ(α) x(k) + G(α) r + Γ d``
(:func:`closed_loop_matrix`, :func:`reference_matrix`, :func:`disturbance_vector`); with
``κ = 0`` (plain MPC) the integral does not act and the loop is the ``(θ, θ̇)`` block. With
one period of input delay the state gains the torque's acceleration of the last period
(``delay=True``). Everything is per joint: the gains are ``K_mpc = k ⊗ I_n``, the same for
every joint, and a joint's ``α`` is its diagonal inertia ratio (coupling ignored).
:func:`stable_alpha_range` is the range ``[α_lo, α_hi]`` of ``α`` around 1 for which the loop
is stable (the gain margins are ``α_hi`` and ``1/α_lo``); :func:`simulate` steps the law's own
difference equations, not ``Φ``, to check it.

Units: Δt in s; θ in rad; ``k`` and ``σ₀`` in 1/s², ``σ₁`` in 1/s, ``κ`` in 1/s³; ``α``,
``β`` and ``K_I,i`` dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..config import ControllerConfig
from ..control.mpc import integral_coefficients, k_mpc, k_mpc_row

__all__ = [
    "LoopGains",
    "loop_gains",
    "closed_loop_matrix",
    "reference_matrix",
    "disturbance_vector",
    "eigenvalues",
    "spectral_radius",
    "spectral_radii",
    "Response",
    "simulate",
    "stable_alpha_range",
]

#: The range of α the stability search covers; stable at an end means "at least this far".
_ALPHA_SEARCH = (1e-4, 1e4)


@dataclass(frozen=True)
class LoopGains:
    """The scalar constants of one joint's MPC-I loop (as :class:`~mpci_codegen.control.joint.JointGains`).

    Attributes:
        dt: control period Δt [s].
        k: the row of ``K_mpc = k ⊗ I_n`` (p values) [1/s²].
        sigma0: Σ k_i [1/s²]; ``sigma1``: Δt Σ i k_i [1/s].
        kappa: Σ k_i K_I,i (2i+1) / Δt [1/s³]; 0 for plain MPC.

    """

    dt: float
    k: tuple[float, ...]
    sigma0: float
    sigma1: float
    kappa: float

    @property
    def p(self) -> int:
        """Prediction horizon [steps]."""
        return len(self.k)

    @property
    def beta(self) -> float:
        """``κ / (σ₀ σ₁)`` [1]: the continuous-time loop's smallest stable α (Routh)."""
        return self.kappa / (self.sigma0 * self.sigma1)

    @property
    def integral(self) -> bool:
        """Whether the integral acts (κ ≠ 0): MPC-I, else MPC."""
        return self.kappa != 0.0

    def without_integral(self) -> "LoopGains":
        """The same loop with κ = 0: joint-space MPC."""
        return LoopGains(self.dt, self.k, self.sigma0, self.sigma1, 0.0)

    @classmethod
    def from_config(cls, cfg: ControllerConfig) -> "LoopGains":
        """The loop of a configuration's controller (its ``dt``, ``p``, ``m``, weights, ``k_i``)."""
        return loop_gains(
            cfg.controller.dt,
            cfg.controller.p,
            cfg.controller.m,
            cfg.controller.gamma_theta,
            cfg.controller.gamma_w,
            cfg.controller.k_i,
        )


def loop_gains(
    dt: float,
    p: int,
    m: int,
    gamma_theta: Sequence[float],
    gamma_w: Sequence[float],
    k_i: Sequence[float],
    exact: bool = True,
) -> LoopGains:
    """:class:`LoopGains` of weights; ``exact`` as the generated C (rationals), else NumPy (faster)."""
    if exact:
        k = k_mpc_row(p, m, dt, gamma_theta, gamma_w)
    else:
        k = k_mpc(1, p, m, dt, gamma_theta, gamma_w)[0]
    c = integral_coefficients(p)
    return LoopGains(
        dt=float(dt),
        k=tuple(float(x) for x in k),
        sigma0=math.fsum(k),
        sigma1=dt * math.fsum((i + 1) * k[i] for i in range(p)),
        kappa=math.fsum(k[i] * k_i[i] * c[i] for i in range(p)) / dt,
    )


def _plant(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The held double integrator: ``(θ, θ̇)⁺ = F (θ, θ̇) + b a`` for an acceleration ``a``."""
    return np.array([[1.0, dt], [0.0, 1.0]]), np.array([dt * dt / 2, dt])


def closed_loop_matrix(g: LoopGains, alpha: float = 1.0, delay: bool = False) -> np.ndarray:
    """``Φ(α)`` of ``x(k+1) = Φ x(k) + G r + Γ d`` [mixed units: state (θ, θ̇, z)].

    3 × 3 for MPC-I (2 × 2 for MPC, without ``z``); with ``delay`` one more state, the
    commanded acceleration of the last period (applied this period) [rad/s²].
    """
    dt = g.dt
    f, b = _plant(dt)
    # w = −(σ₀ + κΔt) θ − σ₁ θ̇ + κ z + (reference terms): the law's row on the state
    row = np.array([-(g.sigma0 + g.kappa * dt), -g.sigma1, g.kappa])
    nx = 3 if g.integral else 2
    row = row[:nx]
    top = np.zeros((nx, nx))
    top[:2, :2] = f
    if g.integral:
        top[2, :] = [-dt, 0.0, 1.0]
    if not delay:
        out = top.copy()
        out[:2, :] += alpha * np.outer(b, row)
        return out
    out = np.zeros((nx + 1, nx + 1))
    out[:nx, :nx] = top
    out[:2, nx] = alpha * b
    out[nx, :nx] = row
    return out


def reference_matrix(g: LoopGains, alpha: float = 1.0) -> np.ndarray:
    """``G(α)``, ``nx × (p+1)``: the effect of ``r = (θd(k), θd(k+1), …, θd(k+p))`` [rad] on ``x(k+1)``."""
    dt = g.dt
    _, b = _plant(dt)
    nx = 3 if g.integral else 2
    law = np.array([g.kappa * dt, *g.k])  # w's coefficients on r
    out = np.zeros((nx, g.p + 1))
    out[:2, :] = alpha * np.outer(b, law)
    if g.integral:
        out[2, 0] = dt
    return out


def disturbance_vector(g: LoopGains) -> np.ndarray:
    """``Γ``: the effect of a constant acceleration disturbance ``d`` [rad/s²] on ``x(k+1)``."""
    _, b = _plant(g.dt)
    return np.concatenate([b, np.zeros(1 if g.integral else 0)])


def eigenvalues(g: LoopGains, alpha: float = 1.0, delay: bool = False) -> np.ndarray:
    """The closed loop's poles (eigenvalues of ``Φ(α)``), largest modulus first."""
    lam = np.linalg.eigvals(closed_loop_matrix(g, alpha, delay))
    return lam[np.argsort(-np.abs(lam), kind="stable")]


def spectral_radius(g: LoopGains, alpha: float = 1.0, delay: bool = False) -> float:
    """``max |λ(Φ(α))|`` [1]: below 1 the loop is stable."""
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(g, alpha, delay)))))


def spectral_radii(g: LoopGains, alphas: np.ndarray, delay: bool = False) -> np.ndarray:
    """``ρ(Φ(α))`` [1] at each of ``alphas`` at once (``Φ`` is affine in α)."""
    base = closed_loop_matrix(g, 0.0, delay)
    slope = closed_loop_matrix(g, 1.0, delay) - base  # Φ is affine in α
    stack = base[None] + alphas[:, None, None] * slope[None]
    return np.max(np.abs(np.linalg.eigvals(stack)), axis=1)


@dataclass
class Response:
    """A simulated response of the loop, one row per period ``k = 0…N``.

    Attributes:
        t: times [s]; ``theta`` [rad], ``dtheta`` [rad/s], ``z`` [rad·s]: the state at ``t``;
        w: the commanded acceleration of period ``k`` [rad/s²] (N rows); ``ref``: θd(k) [rad].
    """

    t: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    z: np.ndarray
    w: np.ndarray
    ref: np.ndarray


def simulate(
    g: LoopGains,
    steps: int,
    alpha: float = 1.0,
    reference: float | Callable[[int], float] = 1.0,
    d: float = 0.0,
    x0: Sequence[float] = (0.0, 0.0, 0.0),
    delay: bool = False,
) -> Response:
    """Run the law's own difference equations (not ``Φ``) for ``steps`` periods.

    ``reference``: θd [rad], a constant (a step at ``k = 0`` from a loop at rest) or a
    function of the period index ``k`` (its preview is ``reference(k+i)``); ``d`` the
    disturbance [rad/s²]; ``x0`` = (θ, θ̇, z) at ``k = 0``; ``delay``: the plant applies the
    last period's ``w`` (the first period none).
    """
    ref = (lambda _k: float(reference)) if not callable(reference) else reference
    dt = g.dt
    th, dth, z = (float(v) for v in x0)
    pending = 0.0
    out = {key: [] for key in ("theta", "dtheta", "z", "w", "ref")}
    for k in range(steps + 1):
        out["theta"].append(th)
        out["dtheta"].append(dth)
        out["z"].append(z)
        if k == steps:
            break
        now = ref(k)
        out["ref"].append(now)
        if g.integral:
            z = z + (now - th) * dt
        w = math.fsum(ki * (ref(k + i + 1) - th - (i + 1) * dt * dth) for i, ki in enumerate(g.k)) + g.kappa * z
        out["w"].append(w)
        applied, pending = (pending, w) if delay else (w, 0.0)
        acc = alpha * applied + d
        th, dth = th + dt * dth + dt * dt / 2 * acc, dth + dt * acc
    arr = {key: np.array(val) for key, val in out.items()}
    return Response(t=np.arange(steps + 1) * dt, **arr)


def stable_alpha_range(
    g: LoopGains, delay: bool = False, search: tuple[float, float] = _ALPHA_SEARCH, points: int = 801
) -> tuple[float, float] | None:
    """``(α_lo, α_hi)``: the interval of α around 1 where ``ρ(Φ(α)) < 1``; ``None`` if α = 1 is unstable.

    A log-spaced search over ``search`` (``points`` values), each edge then refined by
    bisection to a relative 1e-9. Stable up to an end of the search reads 0 (below) or
    ``inf`` (above).
    """
    if spectral_radius(g, 1.0, delay) >= 1.0:
        return None
    alphas = np.unique(np.concatenate([np.geomspace(*search, points), [1.0]]))
    stable = spectral_radii(g, alphas, delay) < 1.0
    one = int(np.searchsorted(alphas, 1.0))
    stable[one] = True
    lo = one
    while lo > 0 and stable[lo - 1]:
        lo -= 1
    hi = one
    while hi < len(alphas) - 1 and stable[hi + 1]:
        hi += 1

    def edge(inside: float, outside: float) -> float:
        for _ in range(200):
            if abs(outside - inside) <= 1e-9 * inside:
                break
            mid = math.sqrt(inside * outside)
            if spectral_radius(g, mid, delay) < 1.0:
                inside = mid
            else:
                outside = mid
        return inside

    a_lo = 0.0 if lo == 0 else edge(alphas[lo], alphas[lo - 1])
    a_hi = math.inf if hi == len(alphas) - 1 else edge(alphas[hi], alphas[hi + 1])
    return a_lo, a_hi

"""MPC-I gains: the closed loop of one joint, its analysis, and a rule that proposes weights.

**The loop.** Computed torque ``τ = M w + h`` makes each joint a double integrator in the
nominal case. With a model error the joint's acceleration is ``α w + d``: ``α`` [1] is the
ratio of the model's inertia to the true one (the mass error factor, 1 when the model is
exact), ``d`` [rad/s²] an unknown constant (or slowly varying) disturbance. The plant is
held over each period (zero-order hold, exact for a double integrator), and the law is
MPC-I of :mod:`mpci_codegen.control.joint` with its ``p``-step preview::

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

**The analysis** (:func:`analyse`): eigenvalues and spectral radius of ``Φ(α)``; the range
``[α_lo, α_hi]`` of ``α`` around 1 for which the loop is stable, found by a search over
``α``; the gain margins ``α_hi`` and ``1/α_lo``; the stability with one period of delay;
the 2 % settling time and the overshoot of a step of the set point; the steady error to a
constant ``d`` (zero for MPC-I, ``−d/(α σ₀)`` for MPC); the time the integral takes to
remove a step of ``d``; the −3 dB bandwidth of the set-point loop; the time constant of the
slowest pole.

**The rule** (:func:`propose`) keeps the paper's shapes, ``Γθ,i = Gθ (p+1−i)/p``,
``Γw,j = Gw (m+1−j)/m``, ``K_I,i = c``, with ``Gθ = 150`` (the paper's; the gain depends
only on ``Gw/Gθ``). It writes the integral gain as ``κ = β σ₀ σ₁``: for the continuous-time
loop ``s³ + α(σ₁s² + σ₀s + κ)``, Routh's condition is ``α > κ/(σ₀σ₁) = β``, so ``β`` is the
smallest tolerable ``α``. It then searches ``Gw`` from soft to stiff and takes the softest
whose loop, with the largest ``β`` (at most :data:`BETA_MAX` = 0.25) that keeps ``α_lo``
below ``α_min / margin``, is stable
up to ``α_max · margin`` and settles within the settling time (or reaches the bandwidth)
at ``α = 1``. See ``docs/gains.md`` for the alternatives tried.

Units: Δt, times in s; θ in rad; frequencies in Hz; ``k`` and ``σ₀`` in 1/s², ``σ₁`` in
1/s, ``κ`` in 1/s³; ``α``, ``β``, margins and ``K_I,i`` dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..config import ControllerConfig
from ..errors import MpciError
from .mpc import integral_coefficients, k_mpc, k_mpc_row

__all__ = [
    "GainsError",
    "InfeasibleGainsError",
    "LoopGains",
    "loop_gains",
    "closed_loop_matrix",
    "reference_matrix",
    "disturbance_vector",
    "eigenvalues",
    "spectral_radius",
    "simulate",
    "stable_alpha_range",
    "settling_time",
    "overshoot",
    "steady_state_error",
    "disturbance_recovery_time",
    "bandwidth",
    "time_constant",
    "Analysis",
    "analyse",
    "GainSpec",
    "Proposal",
    "propose",
    "shaped_weights",
    "THETA_SCALE",
    "SETTLING_BAND",
    "BETA_MAX",
]

#: ``Gθ``, the first prediction weight of the rule (the paper's 150) [1/rad].
THETA_SCALE = 150.0
#: The settling band: 2 % of the step.
SETTLING_BAND = 0.02
#: The largest β the rule gives: a wider integral adds step overshoot faster than it removes ``d``.
BETA_MAX = 0.25
#: The range of α the stability search covers; stable at an end means "at least this far".
_ALPHA_SEARCH = (1e-4, 1e4)


class GainsError(MpciError, ValueError):
    """A gain specification that is out of range, or a configuration the analysis cannot use.

    Attributes:
        field: the offending input (``settling_time``, ``alpha_min``), or ``""``.

    """

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class InfeasibleGainsError(GainsError):
    """No gains of the paper's shapes meet the specification; the message says what would."""


# -- the loop -------------------------------------------------------------------------------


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
        return loop_gains(cfg.dt, cfg.p, cfg.m, cfg.gamma_theta, cfg.gamma_w, cfg.k_i)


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


def _radii(g: LoopGains, alphas: np.ndarray, delay: bool) -> np.ndarray:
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


# -- figures of merit -----------------------------------------------------------------------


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
    stable = _radii(g, alphas, delay) < 1.0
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


def _loop(g: LoopGains, alpha: float, delay: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Φ, G, Γ)`` of the loop, with the delay's extra state if asked (see :func:`closed_loop_matrix`)."""
    phi = closed_loop_matrix(g, alpha, delay)
    nx = phi.shape[0]
    if not delay:
        return phi, reference_matrix(g, alpha), disturbance_vector(g)
    gr = np.zeros((nx, g.p + 1))
    if g.integral:
        gr[2, 0] = g.dt
    gr[nx - 1, :] = [g.kappa * g.dt, *g.k]  # the command, applied next period
    gd = np.zeros(nx)
    gd[:2] = _plant(g.dt)[1]
    return phi, gr, gd


def _horizon(rho: float) -> int:
    """Periods after which every mode has decayed by 1e-10 (at least 400, at most 2e6)."""
    if rho <= 0.0:
        return 400
    return int(min(max(400, math.ceil(math.log(1e-10) / math.log(rho)) + 40), 2_000_000))


def _transient(phi: np.ndarray, x0: np.ndarray, steps: int) -> np.ndarray:
    """``θ`` of ``x(k+1) = Φ x(k)`` from ``x0``, ``k = 0…steps`` (blocks of matrix powers)."""
    block = 256
    powers = [np.eye(phi.shape[0])]
    for _ in range(block - 1):
        powers.append(phi @ powers[-1])
    first = np.array([pw[0] for pw in powers])  # θ's row of Φ^j
    jump = phi @ powers[-1]
    out, v = [], x0.astype(float)
    for _ in range(steps // block + 1):
        out.append(first @ v)
        v = jump @ v
    return np.concatenate(out)[: steps + 1]


def _response(g: LoopGains, alpha: float, delay: bool, r: float, d: float) -> np.ndarray | None:
    """``θ(k)`` from rest at 0 for a set point ``r`` held over the preview and a constant ``d`` (``None``: unstable)."""
    phi, gr, gd = _loop(g, alpha, delay)
    rho = float(np.max(np.abs(np.linalg.eigvals(phi))))
    if rho >= 1.0:
        return None
    rest = np.linalg.solve(np.eye(phi.shape[0]) - phi, gr.sum(axis=1) * r + gd * d)
    return rest[0] + _transient(phi, -rest, _horizon(rho))


def _settle(values: np.ndarray, final: float, band: float, dt: float) -> float:
    outside = np.nonzero(np.abs(values - final) > band)[0]
    if outside.size and outside[-1] == values.size - 1:
        return math.inf  # still outside at the end of the horizon
    return 0.0 if outside.size == 0 else float((outside[-1] + 1) * dt)


def settling_time(g: LoopGains, alpha: float = 1.0, band: float = SETTLING_BAND, delay: bool = False) -> float:
    """2 % settling time [s] of a unit step of the set point (θd(k+i) = 1 for k ≥ 0, at rest at 0).

    The first period after which every sample stays within ``band`` of 1; ``inf`` if the
    loop is unstable. Sampled at the control period (what the controller sees), over the
    time every mode takes to decay by 1e-10.
    """
    theta = _response(g, alpha, delay, 1.0, 0.0)
    return math.inf if theta is None else _settle(theta, 1.0, band, g.dt)


def overshoot(g: LoopGains, alpha: float = 1.0, delay: bool = False) -> float:
    """Largest excursion past the set point of a unit step, as a fraction of the step [1]; ``inf`` if unstable."""
    theta = _response(g, alpha, delay, 1.0, 0.0)
    return math.inf if theta is None else float(max(0.0, theta.max() - 1.0))


def steady_state_error(g: LoopGains, alpha: float = 1.0, d: float = 1.0) -> float:
    """``θd − θ`` [rad] at rest under a constant disturbance ``d`` [rad/s²] (set point 0).

    From the fixed point ``x = (I − Φ)⁻¹ Γ d``; MPC-I's integral makes it zero, MPC's is
    ``−d/(α σ₀)``. Raises :class:`GainsError` if the loop is unstable (no rest state).
    """
    if spectral_radius(g, alpha) >= 1.0:
        raise GainsError("alpha", f"the loop is unstable at alpha = {alpha:g}: it has no steady state")
    phi = closed_loop_matrix(g, alpha)
    x = np.linalg.solve(np.eye(phi.shape[0]) - phi, disturbance_vector(g) * d)
    return float(-x[0])


def disturbance_recovery_time(g: LoopGains, alpha: float = 1.0, band: float = SETTLING_BAND) -> float:
    """Time [s] after a step of ``d`` for the error to stay within ``band`` of its peak around its final value.

    For MPC-I the final value is 0: the time the integral takes to remove a constant
    model error; ``inf`` if the loop is unstable.
    """
    theta = _response(g, alpha, False, 0.0, 1.0)
    if theta is None:
        return math.inf
    err = -theta
    return _settle(err, steady_state_error(g, alpha), band * float(np.max(np.abs(err))), g.dt)


def _set_point_response(g: LoopGains, alpha: float, omega: np.ndarray) -> np.ndarray:
    """``θ/θd`` at ``e^{jωΔt}`` for a set point held over the preview (θd(k+i) = θd(k))."""
    phi = closed_loop_matrix(g, alpha)
    gr = reference_matrix(g, alpha).sum(axis=1)
    zs = np.exp(1j * np.asarray(omega, dtype=float) * g.dt)
    stack = zs[:, None, None] * np.eye(phi.shape[0])[None] - phi[None]
    rhs = np.broadcast_to(gr.astype(complex)[None, :, None], (zs.size, phi.shape[0], 1))
    return np.linalg.solve(stack, rhs)[:, 0, 0]


def bandwidth(g: LoopGains, alpha: float = 1.0) -> float:
    """−3 dB frequency [Hz] of the set-point loop ``θ/θd`` (preview held at θd(k)).

    The lowest frequency where ``|θ/θd|`` falls below ``1/√2``; ``inf`` if it does not
    below the Nyquist frequency ``1/(2Δt)``; ``nan`` if the loop is unstable.
    """
    if spectral_radius(g, alpha) >= 1.0:
        return math.nan
    nyquist = math.pi / g.dt
    omega = np.linspace(0.0, nyquist, 4001)
    mag = np.abs(_set_point_response(g, alpha, omega))
    below = np.nonzero(mag < 1 / math.sqrt(2))[0]
    if below.size == 0:
        return math.inf
    hi = omega[below[0]]
    lo = omega[below[0] - 1]
    for _ in range(60):
        mid = (lo + hi) / 2
        if abs(_set_point_response(g, alpha, np.array([mid]))[0]) < 1 / math.sqrt(2):
            hi = mid
        else:
            lo = mid
    return float(hi / (2 * math.pi))


def time_constant(g: LoopGains, alpha: float = 1.0, delay: bool = False) -> float:
    """``−Δt / ln ρ`` [s]: the time constant of the slowest pole; ``inf`` if ``ρ ≥ 1``."""
    rho = spectral_radius(g, alpha, delay)
    return math.inf if rho >= 1.0 else -g.dt / math.log(rho)


# -- the whole analysis ---------------------------------------------------------------------


@dataclass(frozen=True)
class Analysis:
    """What :func:`analyse` finds for one loop (see the module docstring).

    Attributes:
        gains: the loop.
        rho: spectral radius at α = 1 [1]; ``poles``: the poles at α = 1.
        alpha_range: ``(α_lo, α_hi)`` of stability, or ``None``.
        delay_stable: stable at α = 1 with one period of input delay; ``delay_alpha_range`` likewise.
        settling_time: 2 % step settling at α = 1 [s]; ``overshoot`` [1].
        settling_at: settling time [s] at each α of ``alpha_checked``.
        steady_error: steady error to d = 1 rad/s² at α = 1 [rad].
        recovery_time: time to remove a step of d [s].
        bandwidth: −3 dB set-point bandwidth at α = 1 [Hz]; ``time_constant`` of the slowest pole [s].

    """

    gains: LoopGains
    rho: float
    poles: tuple[complex, ...]
    alpha_range: tuple[float, float] | None
    delay_stable: bool
    delay_alpha_range: tuple[float, float] | None
    settling_time: float
    overshoot: float
    alpha_checked: tuple[float, ...]
    settling_at: tuple[float, ...]
    steady_error: float
    recovery_time: float
    bandwidth: float
    time_constant: float

    @property
    def gain_margin(self) -> tuple[float, float]:
        """``(α_hi, 1/α_lo)`` [1]: how far α may grow and shrink from 1 before instability (0, 0 if unstable)."""
        if self.alpha_range is None:
            return 0.0, 0.0
        lo, hi = self.alpha_range
        return hi, (math.inf if lo == 0 else 1 / lo)

    def lines(self) -> list[str]:
        """A few lines for a terminal."""
        g = self.gains
        out = [
            f"  k = [{', '.join(f'{x:.4g}' for x in g.k)}] 1/s², sigma0 = {g.sigma0:.4g} 1/s², "
            f"sigma1 = {g.sigma1:.4g} 1/s, kappa = {g.kappa:.4g} 1/s³ (beta = {g.beta:.3g})",
        ]
        if self.alpha_range is None:
            out.append(f"  UNSTABLE at alpha = 1 (spectral radius {self.rho:.4f})")
            return out
        lo, hi = self.alpha_range
        up, down = self.gain_margin
        delay = (
            f"stable for alpha in [{_num(self.delay_alpha_range[0])}, {_num(self.delay_alpha_range[1])}]"
            if self.delay_alpha_range
            else "unstable"
        )
        at = ", ".join(
            f"{ts:.3g} s at {a:g}" if math.isfinite(ts) else f"unstable at {a:g}"
            for a, ts in zip(self.alpha_checked, self.settling_at, strict=True)
        )
        out += [
            f"  stable for alpha in [{_num(lo)}, {_num(hi)}]: gain margin x{_num(up)} up, /{_num(down)} down; "
            f"one period of delay: {delay}",
            f"  step: settling (2 %) {self.settling_time:.3g} s, overshoot {100 * self.overshoot:.3g} %; settling {at}",
            f"  spectral radius {self.rho:.4f} (slowest time constant {self.time_constant:.3g} s), "
            f"bandwidth {_num(self.bandwidth)} Hz, error to a constant d: {self.steady_error:.2g} rad per rad/s², "
            f"removed in {self.recovery_time:.3g} s",
        ]
        return out


def _num(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.3g}"


def analyse(g: LoopGains, alphas: Sequence[float] = (0.5, 1.5)) -> Analysis:
    """The figures of merit of a loop; ``alphas``: where the settling time is also given."""
    rho = spectral_radius(g, 1.0)
    stable = rho < 1.0
    poles = tuple(complex(x) for x in eigenvalues(g, 1.0))
    alphas = tuple(float(a) for a in alphas)
    return Analysis(
        gains=g,
        rho=rho,
        poles=poles,
        alpha_range=stable_alpha_range(g),
        delay_stable=spectral_radius(g, 1.0, delay=True) < 1.0,
        delay_alpha_range=stable_alpha_range(g, delay=True),
        settling_time=settling_time(g),
        overshoot=overshoot(g),
        alpha_checked=alphas,
        settling_at=tuple(settling_time(g, a) for a in alphas),
        steady_error=steady_state_error(g) if stable else math.nan,
        recovery_time=disturbance_recovery_time(g),
        bandwidth=bandwidth(g),
        time_constant=time_constant(g),
    )


# -- the rule -------------------------------------------------------------------------------


def shaped_weights(p: int, m: int, theta_scale: float, w_scale: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The paper's shapes: ``Γθ,i = Gθ (p+1−i)/p`` [1/rad], ``Γw,j = Gw (m+1−j)/m`` [s²/rad]."""
    return (
        tuple(theta_scale * (p - i) / p for i in range(p)),
        tuple(w_scale * (m - j) / m for j in range(m)),
    )


def _positive(name: str, value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise GainsError(name, f"must be a finite number > 0 {what}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class GainSpec:
    """What a control engineer asks of one joint's loop.

    Attributes:
        dt: control period Δt [s]; ``p``, ``m``: the horizons [steps], ``p ≥ m ≥ 1``.
        settling_time: 2 % settling time of a set-point step at α = 1 [s], at most; or
        bandwidth: the set-point loop's −3 dB bandwidth at α = 1 [Hz], at least (give one).
        alpha_min, alpha_max: the mass error factors to tolerate [1], ``alpha_min ≤ 1 ≤ alpha_max``.
        margin: the loop must stay stable for α in ``[alpha_min / margin, alpha_max · margin]`` [1, ≥ 1].
        delay: also stable with one period of input delay over ``[alpha_min, alpha_max]``.

    Raises :class:`GainsError` naming the field when a value is out of range.
    """

    dt: float
    p: int
    m: int
    settling_time: float | None = None
    bandwidth: float | None = None
    alpha_min: float = 0.5
    alpha_max: float = 1.5
    margin: float = 2.0
    delay: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", _positive("dt", self.dt, "[s]"))
        for name in ("p", "m"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or val < 1:
                raise GainsError(name, f"must be an integer >= 1 [steps], got {val!r}")
        if self.p < self.m:
            raise GainsError("p", f"the prediction horizon p={self.p} must be >= the control horizon m={self.m}")
        if (self.settling_time is None) == (self.bandwidth is None):
            raise GainsError("settling_time", "give exactly one of a settling time [s] and a bandwidth [Hz]")
        fastest = 3 * self.dt
        if self.settling_time is not None:
            ts = _positive("settling_time", self.settling_time, "[s]")
            if ts < fastest:
                raise GainsError(
                    "settling_time",
                    f"{ts:g} s is shorter than the period allows: a loop of three states (θ, θ̇, z) sampled "
                    f"every {self.dt:g} s settles in 3 periods at best (deadbeat); ask for at least {fastest:g} s",
                )
            object.__setattr__(self, "settling_time", ts)
        else:
            bw = _positive("bandwidth", self.bandwidth, "[Hz]")
            nyquist = 1 / (2 * self.dt)
            if bw >= nyquist:
                raise GainsError(
                    "bandwidth",
                    f"{bw:g} Hz is not below the Nyquist frequency 1/(2 dt) = {nyquist:g} Hz of a {self.dt:g} s "
                    "period; ask for less, or a shorter period",
                )
            object.__setattr__(self, "bandwidth", bw)
        lo = _positive("alpha_min", self.alpha_min, "(the smallest mass error factor)")
        hi = _positive("alpha_max", self.alpha_max, "(the largest mass error factor)")
        if not lo <= 1.0 <= hi:
            raise GainsError(
                "alpha_min" if lo > 1 else "alpha_max",
                f"the range [{lo:g}, {hi:g}] must contain 1, the exact model (alpha = model inertia / true "
                "inertia): give alpha_min <= 1 <= alpha_max, e.g. 0.5 and 1.5",
            )
        object.__setattr__(self, "alpha_min", lo)
        object.__setattr__(self, "alpha_max", hi)
        margin = _positive("margin", self.margin, "(a factor on the alpha range)")
        if margin < 1:
            raise GainsError("margin", f"must be >= 1 (1: no margin beyond the alpha range), got {margin:g}")
        object.__setattr__(self, "margin", margin)
        if not isinstance(self.delay, bool):
            raise GainsError("delay", f"must be true or false, got {self.delay!r}")

    @classmethod
    def for_config(cls, cfg: ControllerConfig, **kwargs) -> "GainSpec":
        """A specification with a configuration's ``dt``, ``p`` and ``m``."""
        return cls(dt=cfg.dt, p=cfg.p, m=cfg.m, **kwargs)

    @property
    def robust_range(self) -> tuple[float, float]:
        """``(alpha_min / margin, alpha_max · margin)`` [1]: where the loop must be stable."""
        return self.alpha_min / self.margin, self.alpha_max * self.margin

    def describe(self) -> str:
        """The specification in one line."""
        want = (
            f"settling (2 %) <= {self.settling_time:g} s"
            if self.settling_time is not None
            else f"bandwidth >= {self.bandwidth:g} Hz"
        )
        lo, hi = self.robust_range
        return (
            f"{want} at alpha = 1; alpha in [{self.alpha_min:g}, {self.alpha_max:g}] with margin {self.margin:g}: "
            f"stable for alpha in [{lo:.3g}, {hi:.3g}]" + ("; with one period of delay" if self.delay else "")
        )


@dataclass(frozen=True)
class Proposal:
    """The gains :func:`propose` finds, with their analysis.

    Attributes:
        spec: what was asked.
        gamma_theta, gamma_w, k_i: the weights to paste into ``[controller]``.
        w_scale: ``Gw`` [s²/rad] (``Γw,1``); ``beta``: ``κ/(σ₀σ₁)`` of the result [1].
        gains: the loop of the rounded weights (exact, as the generated C); ``analysis`` its figures.
        notes: what the engineer should know (a poorly damped step, say).

    """

    spec: GainSpec
    gamma_theta: tuple[float, ...]
    gamma_w: tuple[float, ...]
    k_i: tuple[float, ...]
    w_scale: float
    beta: float
    gains: LoopGains
    analysis: Analysis
    notes: tuple[str, ...] = field(default=())

    def toml_lines(self) -> list[str]:
        """The ``[controller]`` lines to paste into a configuration."""

        def fmt(values):
            return "[" + ", ".join(repr(float(v)) for v in values) + "]"

        return [f"gamma_theta = {fmt(self.gamma_theta)}", f"gamma_w = {fmt(self.gamma_w)}", f"k_i = {fmt(self.k_i)}"]

    def config(self, cfg: ControllerConfig) -> ControllerConfig:
        """``cfg`` with the proposed weights (validated)."""
        return cfg.replace(gamma_theta=self.gamma_theta, gamma_w=self.gamma_w, k_i=self.k_i)


class _Rule:
    """The search of :func:`propose` for one specification (see the module docstring)."""

    #: ``Gw/Gθ`` searched, from soft to stiff, 12 per decade.
    RATIOS = np.geomspace(1e1, 1e-8, 9 * 12 + 1)

    def __init__(self, spec: GainSpec):
        self.spec = spec
        lo, hi = spec.robust_range
        self.alphas = np.geomspace(lo, hi, 48)
        self.delay_alphas = np.geomspace(spec.alpha_min, spec.alpha_max, 24)
        self.fastest: tuple[float, float] | None = None  # (settling [s] or bandwidth [Hz], ratio) seen robust

    def unit(self, ratio: float, exact: bool = False) -> LoopGains:
        """The loop at ``Gw = ratio · Gθ`` with ``K_I,i = 1``."""
        s = self.spec
        gt, gw = shaped_weights(s.p, s.m, THETA_SCALE, THETA_SCALE * ratio)
        return loop_gains(s.dt, s.p, s.m, gt, gw, (1.0,) * s.p, exact=exact)

    @staticmethod
    def with_beta(unit: LoopGains, beta: float) -> LoopGains:
        return LoopGains(unit.dt, unit.k, unit.sigma0, unit.sigma1, beta * unit.sigma0 * unit.sigma1)

    def robust(self, g: LoopGains) -> bool:
        """Stable over the range with margin (and with delay over the range, if asked)."""
        if not bool(np.all(_radii(g, self.alphas, False) < 1.0)):
            return False
        return not self.spec.delay or bool(np.all(_radii(g, self.delay_alphas, True) < 1.0))

    def performance(self, g: LoopGains) -> float:
        """Settling time [s] or bandwidth [Hz] at α = 1."""
        return settling_time(g) if self.spec.settling_time is not None else bandwidth(g)

    def meets(self, value: float) -> bool:
        s = self.spec
        if s.settling_time is not None:  # settling times are whole periods: compare with a rounding tolerance
            return value <= s.settling_time * (1 + 1e-9)
        return value >= s.bandwidth

    def largest_beta(self, unit: LoopGains) -> float | None:
        """The largest β up to :data:`BETA_MAX` keeping the loop robust (bisection; α_lo grows with β), or ``None``."""
        lo_alpha = self.spec.robust_range[0]
        if self.robust(self.with_beta(unit, BETA_MAX)):
            return BETA_MAX
        low, high = 1e-6 * lo_alpha, min(2.0 * lo_alpha, BETA_MAX)  # Routh: β < α_lo; sampled, a little less
        if not self.robust(self.with_beta(unit, low)):
            return None
        for _ in range(40):
            mid = (low + high) / 2
            if self.robust(self.with_beta(unit, mid)):
                low = mid
            else:
                high = mid
        return low

    def candidate(self, ratio: float) -> LoopGains | None:
        """The loop at ``ratio`` with the largest robust β, if it meets the specification."""
        unit = self.unit(ratio)
        if not self.robust(unit.without_integral()):
            return None
        beta = self.largest_beta(unit)
        if beta is None:
            return None
        g = self.with_beta(unit, beta)
        value = self.performance(g)
        if self.fastest is None or self._better(value, self.fastest[0]):
            self.fastest = (value, ratio)
        return g if self.meets(value) else None

    def _better(self, a: float, b: float) -> bool:
        return a < b if self.spec.settling_time is not None else a > b

    def search(self) -> float:
        """The softest ratio that meets the specification."""
        previous = None
        for ratio in self.RATIOS:
            if self.candidate(ratio) is not None:
                if previous is None:
                    return float(ratio)
                soft, stiff = previous, float(ratio)  # soft fails, stiff meets
                for _ in range(30):
                    mid = math.sqrt(soft * stiff)
                    if self.candidate(mid) is not None:
                        stiff = mid
                    else:
                        soft = mid
                return stiff
            previous = float(ratio)
        raise self.infeasible()

    def infeasible(self) -> InfeasibleGainsError:
        s = self.spec
        lo, hi = s.robust_range
        where = (
            f"with dt = {s.dt:g} s, p = {s.p}, m = {s.m} and stability for alpha in [{lo:.3g}, {hi:.3g}] "
            f"(alpha in [{s.alpha_min:g}, {s.alpha_max:g}], margin {s.margin:g}"
            + (", with one period of delay)" if s.delay else ")")
        )
        if self.fastest is None or not math.isfinite(self.fastest[0]):
            return InfeasibleGainsError(
                "alpha_max",
                f"no gains of the paper's shapes are stable {where}: ask for a narrower alpha range or a "
                "smaller margin",
            )
        if s.settling_time is not None:
            return InfeasibleGainsError(
                "settling_time",
                f"{s.settling_time:g} s is out of reach {where}: the fastest gains of this rule settle in "
                f"{self.fastest[0]:.3g} s; ask for at least that, a narrower alpha range, a smaller margin or a "
                "shorter period",
            )
        return InfeasibleGainsError(
            "bandwidth",
            f"{s.bandwidth:g} Hz is out of reach {where}: the widest-band gains of this rule reach "
            f"{self.fastest[0]:.3g} Hz; ask for at most that, a narrower alpha range, a smaller margin or a "
            "shorter period",
        )


def _round(x: float, digits: int, down: bool) -> float:
    """``x`` to ``digits`` significant digits, rounded toward zero if ``down`` else away."""
    if x == 0:
        return 0.0
    exponent = math.floor(math.log10(abs(x))) - digits + 1
    mantissa = x / 10.0**exponent
    mantissa = math.floor(mantissa * (1 + 1e-12)) if down else math.ceil(mantissa * (1 - 1e-12))
    return float(f"{mantissa}e{exponent}")  # the decimal number, not a product with rounding noise


def propose(spec: GainSpec) -> Proposal:
    """Weights of the paper's shapes that meet ``spec`` (see the module docstring for the rule).

    The search runs on NumPy's gains; the result is rounded to 3 significant digits (more
    if the rounded weights miss the specification) and analysed exactly. Raises
    :class:`InfeasibleGainsError` when no weights of these shapes meet it, with the figure
    that can be reached.
    """
    rule = _Rule(spec)
    ratio = rule.search()
    unit = rule.unit(ratio)
    beta = rule.largest_beta(unit)
    assert beta is not None  # the search returned a robust ratio
    c = beta * unit.sigma0 * unit.sigma1 / unit.kappa  # K_I,i: κ = c Σ k_i (2i+1) / Δt
    w_scale = THETA_SCALE * ratio
    found = None
    for digits in (3, 4, 5, 6, 8, 12):
        # round toward the stiffer Γw and the smaller K_I first (faster, α_lo lower), then the others
        for gw_down, c_down in ((True, True), (True, False), (False, True), (False, False)):
            gw_r, c_r = _round(w_scale, digits, gw_down), _round(c, digits, c_down)
            gt, gw = shaped_weights(spec.p, spec.m, THETA_SCALE, gw_r)
            gt = tuple(float(f"{x:.{digits + 2}g}") for x in gt)
            gw = tuple(_round(x, digits, gw_down) for x in gw)
            g = loop_gains(spec.dt, spec.p, spec.m, gt, gw, (c_r,) * spec.p)
            if rule.robust(g) and rule.meets(rule.performance(g)):
                found = gt, gw, gw_r, c_r, g
                break
        if found:
            break
    if found is None:  # pragma: no cover - the unrounded weights met the spec in the search
        raise InfeasibleGainsError("", f"the proposed weights miss the specification once rounded: {spec.describe()}")
    gt, gw, gw_r, c_r, g = found
    analysis = analyse(g, (spec.alpha_min, spec.alpha_max))
    notes = []
    if analysis.overshoot > 0.3:
        notes.append(
            f"the step overshoots by {100 * analysis.overshoot:.0f} %: with these shapes the damping grows with "
            f"the horizon p dt = {spec.p * spec.dt:g} s; a longer horizon (larger p) damps it"
        )
    return Proposal(
        spec=spec,
        gamma_theta=gt,
        gamma_w=gw,
        k_i=(c_r,) * spec.p,
        w_scale=gw_r,
        beta=g.beta,
        gains=g,
        analysis=analysis,
        notes=tuple(notes),
    )

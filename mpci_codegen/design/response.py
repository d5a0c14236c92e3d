"""The response of one joint's loop (:mod:`.loop`): settling, overshoot, removal of a disturbance, bandwidth.

The figures of :func:`analyse`: eigenvalues and spectral radius of ``Φ(α)``; the range
``[α_lo, α_hi]`` of ``α`` around 1 for which the loop is stable; the gain margins ``α_hi``
and ``1/α_lo``; the stability with one period of delay; the 2 % settling time and the
overshoot of a step of the set point; the steady error to a constant ``d`` (zero for MPC-I,
``−d/(α σ₀)`` for MPC); the time the integral takes to remove a step of ``d``; the −3 dB
bandwidth of the set-point loop; the time constant of the slowest pole.

Units: times in s; θ in rad; frequencies in Hz; ``d`` in rad/s²; ``α``, overshoot and
margins dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import GainsError
from .loop import (
    LoopGains,
    closed_loop_matrix,
    disturbance_vector,
    eigenvalues,
    reference_matrix,
    spectral_radius,
    stable_alpha_range,
)

__all__ = [
    "SETTLING_BAND",
    "settling_time",
    "overshoot",
    "steady_state_error",
    "disturbance_recovery_time",
    "bandwidth",
    "time_constant",
    "Analysis",
    "analyse",
]

#: The settling band: 2 % of the step.
SETTLING_BAND = 0.02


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
    gd[:2] = disturbance_vector(g)[:2]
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

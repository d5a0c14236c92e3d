"""One joint's MPC-I loop with ``d`` periods of input delay, compensated or not.

The torque computed from the measurement at period ``k`` acts during period ``k + d``; until
then the robot applies the commands already in flight, ``w(k−d) … w(k−1)``. A compensated law
computes its command for the state at the time it acts: it predicts ``(θ̂, θ̂̇)`` at ``k + d``
from the measured state and the commands in flight, through the law's own model (each joint a
double integrator, held over a period), and runs MPC-I there with the preview shifted by ``d``::

    θ̂(0) = θ(k), θ̂̇(0) = θ̇(k)
    for j = 0 … d−1:  a_j = w(k−d+j) − κ z(k)      (the integral's estimate of the disturbance)
                      θ̂ ← θ̂ + Δt θ̂̇ + Δt²/2 a_j,  θ̂̇ ← θ̂̇ + Δt a_j
    z(k+1) = z(k) + (θd(k) − θ(k)) Δt               (the integral takes the measured error)
    w(k)   = Σ_i k_i (θd(k+d+i) − θ̂ − iΔt θ̂̇) + κ z(k+1)

:data:`COMPENSATIONS` names the alternatives tried (``docs/design/delay.md``): ``"none"`` (the
law of :mod:`.loop` on the measurement); ``"model"`` (the prediction without the integral's
estimate: ``a_j = w(k−d+j)``); ``"model+integral"`` (the one above, which the generated C
implements); and, with ``predicted_error``, the integral taking ``θd(k+d) − θ̂`` instead. The
loop is linear, so :func:`closed_loop_matrix` builds ``Φ`` from the law's own step applied to
unit states; :func:`simulate` steps the same equations.

Units: Δt in s; θ in rad, θ̇ in rad/s, z in rad·s, w in rad/s²; ``α`` dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .loop import LoopGains

__all__ = ["COMPENSATIONS", "Compensation", "closed_loop_matrix", "spectral_radius", "simulate", "predict"]

#: The delay compensations compared in ``docs/design/delay.md``; the generated C uses ``"model+integral"``.
COMPENSATIONS = ("none", "model", "model+integral")


@dataclass(frozen=True)
class Compensation:
    """How a law meets ``delay`` periods of input delay.

    Attributes:
        delay: whole periods ``d`` between the measurement and the command's action (0 to 3).
        kind: one of :data:`COMPENSATIONS`.
        predicted_error: the integral takes ``θd(k+d) − θ̂`` (else ``θd(k) − θ(k)``, measured).
    """

    delay: int
    kind: str = "model+integral"
    predicted_error: bool = False

    def __post_init__(self) -> None:
        if self.kind not in COMPENSATIONS:
            raise ValueError(f"compensation must be one of {', '.join(COMPENSATIONS)}, got {self.kind!r}")

    @property
    def shift(self) -> int:
        """Periods by which the law's preview leads the measurement: ``d`` if compensated, else 0."""
        return 0 if self.kind == "none" else self.delay


def predict(dt: float, theta, dtheta, flight: Sequence, estimate=0.0):
    """``(θ̂, θ̂̇)`` after the commands in ``flight`` (oldest first) plus ``estimate`` [rad/s²] act."""
    for w in flight:
        a = w + estimate
        theta, dtheta = theta + dt * dtheta + dt * dt / 2 * a, dtheta + dt * a
    return theta, dtheta


def _law(g: LoopGains, c: Compensation, theta, dtheta, z, flight, ref: Callable[[int], float]):
    """One step of the law: ``(w [rad/s²], z_next [rad·s])`` for the reference ``ref(i)`` = θd(k+i)."""
    dt = g.dt
    if c.kind == "none":
        th, dth = theta, dtheta
    else:
        estimate = -g.kappa * z if c.kind == "model+integral" else 0.0
        th, dth = predict(dt, theta, dtheta, flight, estimate)
    s = c.shift
    error = ref(s) - th if c.predicted_error and c.kind != "none" else ref(0) - theta
    z_next = z + error * dt if g.integral else z
    w = sum(ki * (ref(s + i + 1) - th - (i + 1) * dt * dth) for i, ki in enumerate(g.k)) + g.kappa * z_next
    return w, z_next


def _step(g: LoopGains, c: Compensation, x: np.ndarray, ref, alpha: float, d: float) -> np.ndarray:
    """The loop's state ``(θ, θ̇, z, w(k−d) … w(k−1))`` one period on."""
    theta, dtheta, z = x[0], x[1], x[2]
    flight = list(x[3:])
    w, z_next = _law(g, c, theta, dtheta, z, flight, ref)
    flight.append(w)
    applied = flight.pop(0)
    acc = alpha * applied + d
    dt = g.dt
    return np.array([theta + dt * dtheta + dt * dt / 2 * acc, dtheta + dt * acc, z_next, *flight])


def closed_loop_matrix(g: LoopGains, c: Compensation, alpha: float = 1.0) -> np.ndarray:
    """``Φ(α)``, ``(3 + d) × (3 + d)``: the loop's state map with no reference and no disturbance."""
    size = 3 + c.delay
    zero = lambda _i: 0.0  # noqa: E731
    return np.column_stack([_step(g, c, np.eye(size)[j], zero, alpha, 0.0) for j in range(size)])


def spectral_radius(g: LoopGains, c: Compensation, alpha: float = 1.0) -> float:
    """``max |λ(Φ(α))|`` [1]: below 1 the loop is stable (a plain MPC's ``z`` is a pole at 1: left out)."""
    lam = np.linalg.eigvals(closed_loop_matrix(g, c, alpha))
    if not g.integral:
        lam = np.delete(lam, np.argmin(np.abs(lam - 1.0)))
    return float(np.max(np.abs(lam)))


def simulate(
    g: LoopGains,
    c: Compensation,
    steps: int,
    alpha: float = 1.0,
    reference: float | Callable[[int], float] = 1.0,
    d: float = 0.0,
) -> np.ndarray:
    """θ(k) [rad] for ``k = 0 … steps`` from rest at 0, a reference ``θd(k)`` and a disturbance ``d`` [rad/s²]."""
    ref = (lambda _k: float(reference)) if not callable(reference) else reference
    x = np.zeros(3 + c.delay)
    out = [0.0]
    for k in range(steps):
        x = _step(g, c, x, lambda i, k=k: ref(k + i), alpha, d)
        if not math.isfinite(x[0]):
            break
        out.append(float(x[0]))
    return np.array(out)

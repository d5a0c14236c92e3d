"""The normal axis of a contact task, sampled: how force enters MPC-I, three ways, on one axis.

Along the surface normal ``x`` [m] (into the surface) the tip is, under computed torque, a
double integrator with the mass error factor ``α`` and a disturbance ``d`` [m/s²]
(:mod:`.loop`), pushed back by the contact: ``F = k (x − x_s) + c ẋ`` [N] where ``x > x_s``, 0
elsewhere, ``k`` [N/m] and the surface ``x_s`` [m] unknown to the law. A law's command is an
acceleration ``w`` [m/s²] and a force ``u`` [N] added to the torque (``Jᵀ u``, exact whatever
the inertia), so that over a period::

    ẍ = α w + (u − F) / m + d

``m`` [kg] the tip's effective mass along the normal. The command acts ``delay`` periods after
the measurement it was computed from; the force is measured with white noise ``σ_F`` [N]. The
designs (:data:`DESIGNS`), each with MPC-I's gains of :class:`~.loop.LoopGains`:

* ``stiffness``: the prediction holds a contact stiffness ``k̂``: the force over the horizon is
  ``F(k) + k̂ (x(k+i) − x(k))``, so MPC-I's position preview is ``x + (F_d − F)/k̂``, its
  integral that of the force error over ``k̂``; ``u = F`` measured (the contact force fed
  forward: the axis stays the double integrator the gains were designed for);
* ``stiffness, F_d forward``: the same with ``u = F_d``, the rest of the contact force left to
  the integral;
* ``admittance``: an outer loop ``M_a ẍ_r + D_a ẋ_r = F_d − F`` moves the reference ``x_r``
  that MPC-I follows (``u = 0``: the contact force is a disturbance to its integral);
* ``force PI``: parallel force control on the axis: ``u = F_d + K_P (F_d − F) + K_I ∫(F_d − F)``,
  and ``w = −σ₁ ẋ``, MPC-I's own damping, without a position loop.

:func:`simulate` integrates the contact in :data:`SUBSTEPS` steps a period (semi-implicit
Euler) and returns the force. The study that compares them is
:mod:`mpci_codegen.experiments.force_study`.

Units: m, s, N, kg; ``k`` N/m, ``c`` N·s/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .loop import LoopGains

__all__ = ["DESIGNS", "SUBSTEPS", "Axis", "Design", "StiffnessEstimate", "simulate"]

#: Physics steps per control period.
SUBSTEPS = 20
#: The designs by name (module docstring).
DESIGNS = ("stiffness", "stiffness, F_d forward", "admittance", "force PI")


@dataclass(frozen=True)
class Axis:
    """The normal axis: the tip's effective mass ``m`` [kg], the model's error and the contact.

    Attributes:
        m: effective mass along the normal [kg]; alpha: the mass error factor; d: a
            disturbance [m/s²] (a payload's weight the model lacks, say).
        k: contact stiffness [N/m]; c: contact damping [N·s/m] (``None``: critical for 1 kg).
        x_s: the surface's position [m]; sigma_f: the force sensor's noise [N].
        delay: periods between a measurement and the command computed from it acting.
    """

    m: float = 3.0
    alpha: float = 1.0
    d: float = 0.0
    k: float = 1e4
    c: float | None = None
    x_s: float = 0.0
    sigma_f: float = 0.05
    delay: int = 1

    @property
    def damping(self) -> float:
        """The contact's damping [N·s/m]: ``c``, or ``2 √(k · 1 kg)``."""
        return float(self.c) if self.c is not None else 2.0 * float(np.sqrt(self.k))


@dataclass(frozen=True)
class Design:
    """A design and its constants.

    Attributes:
        name: of :data:`DESIGNS`.
        k_hat: the stiffness the prediction holds [N/m] (``stiffness`` designs).
        m_a, d_a: the admittance's mass [kg] and damping [N·s/m].
        k_p, k_i: the force PI's gains [1], [1/s].
        estimate: ``(k_min, k_max)`` [N/m]: the ``stiffness`` designs estimate ``k`` in contact
            (:class:`StiffnessEstimate`) and predict with ``margin`` times the estimate, within the
            range, starting from ``k_max``; ``None``: ``k_hat`` throughout.
    """

    name: str
    k_hat: float = 1e4
    m_a: float = 1.0
    d_a: float = 2000.0
    k_p: float = 0.5
    k_i: float = 20.0
    estimate: tuple[float, float] | None = None
    margin: float = 1.5


class StiffnessEstimate:
    """The contact's stiffness from the force's secants, taken only where the force has moved.

    Starts at ``k_max``. In contact (the measured force above ``f_min`` [N]) it keeps an anchor
    ``(x_a, F_a)``; once the force is ``step`` [N] away from it, the secant ``(F − F_a)/(x − x_a)``
    is a sample, averaged into the estimate with the weight ``rate``, and the anchor moves
    there. A force that barely moves (a hold, or sensor noise of a few hundredths of a newton)
    gives no sample, so the estimate does not drift where nothing excites it (a least-squares
    fit of ``F = k x + b`` did, to a quarter of the true stiffness on a loop that barely touched).
    :meth:`predicted` is ``margin`` times the estimate, within ``[k_min, k_max]``: an error on the
    high side only slows the loop (``docs/design/force.md``).
    """

    def __init__(self, k_min: float, k_max: float, margin: float, rate: float = 0.5, step: float = 2.0,
                 f_min: float = 1.0):  # fmt: skip
        self.k_min, self.k_max, self.margin, self.rate, self.step, self.f_min = k_min, k_max, margin, rate, step, f_min
        self.k = k_max
        self.anchor = None

    def update(self, x: float, f: float) -> None:
        """One measurement: the position [m] and the measured force [N]."""
        if f < self.f_min:
            self.anchor = None  # out of contact: the next secant starts afresh
            return
        if self.anchor is None:
            self.anchor = (x, f)
            return
        x_a, f_a = self.anchor
        if abs(f - f_a) < self.step or x == x_a:
            return
        sample = (f - f_a) / (x - x_a)
        if sample > 0:
            self.k += self.rate * (float(np.clip(sample, self.k_min, self.k_max)) - self.k)
        self.anchor = (x, f)

    @property
    def predicted(self) -> float:
        """The stiffness the prediction holds [N/m]: ``margin`` times the estimate, within the range."""
        return float(np.clip(self.margin * self.k, self.k_min, self.k_max))


def _force(axis: Axis, x: float, v: float) -> float:
    """The contact's push [N]: unilateral, never pulling."""
    if x <= axis.x_s:
        return 0.0
    return max(0.0, axis.k * (x - axis.x_s) + axis.damping * v)


def _mpci(g: LoopGains, x: float, v: float, z: float, target: float) -> tuple[float, float]:
    """MPC-I toward a constant preview ``target`` [m]: ``(w, z⁺)``."""
    z_next = z + (target - x) * g.dt
    w = sum(k_i * (target - x - (i + 1) * g.dt * v) for i, k_i in enumerate(g.k)) + g.kappa * z_next
    return w, z_next


class _Law:
    """One design's state between steps and its step (module docstring)."""

    def __init__(self, g: LoopGains, design: Design):
        self.g, self.design = g, design
        self.z = 0.0  # MPC-I's integral [m·s]
        self.x_r = self.v_r = None  # the admittance's reference [m, m/s]
        self.e_i = 0.0  # the force PI's integral [N·s]
        est = design.estimate
        self.k_est = None if est is None else StiffnessEstimate(est[0], est[1], design.margin)

    def step(self, x: float, v: float, f: float, f_d: float) -> tuple[float, float]:
        g, dz, name = self.g, self.design, self.design.name
        if name.startswith("stiffness"):
            k_hat = dz.k_hat
            if self.k_est is not None:
                self.k_est.update(x, f)
                k_hat = self.k_est.predicted
            w, self.z = _mpci(g, x, v, self.z, x + (f_d - f) / k_hat)
            return w, (f if name == "stiffness" else f_d)
        if name == "admittance":
            if self.x_r is None:
                self.x_r, self.v_r = x, 0.0
            self.v_r = (self.v_r + g.dt * (f_d - f) / dz.m_a) / (1.0 + g.dt * dz.d_a / dz.m_a)  # implicit: any D_a
            self.x_r += g.dt * self.v_r
            w, self.z = _mpci(g, x, v, self.z, self.x_r)
            return w, 0.0
        if name == "force PI":
            self.e_i += (f_d - f) * g.dt
            return -g.sigma1 * v, f_d + dz.k_p * (f_d - f) + dz.k_i * self.e_i
        raise ValueError(f"no design {name!r}: one of {', '.join(DESIGNS)}")


def simulate(
    g: LoopGains, design: Design, axis: Axis, f_d, seconds: float, x0: float = 0.0, seed: int = 0
) -> dict[str, np.ndarray]:
    """The loop from rest at ``x0`` [m] for ``seconds`` [s], ``f_d(t)`` the desired force [N].

    Returns ``t`` [s], ``x`` [m], ``f`` (the true contact force at each sample) [N] and
    ``f_meas`` (as the law saw it) [N], one row per control step.
    """
    rng = np.random.default_rng(seed)
    law = _Law(g, design)
    x, v, h = x0, 0.0, g.dt / SUBSTEPS
    pending = [(0.0, 0.0)] * axis.delay
    out = {key: [] for key in ("t", "x", "f", "f_meas")}
    for n in range(int(round(seconds / g.dt))):
        t = n * g.dt
        f = _force(axis, x, v)
        f_meas = f + rng.normal(scale=axis.sigma_f) if axis.sigma_f else f
        for key, value in zip(out, (t, x, f, f_meas), strict=True):
            out[key].append(value)
        pending.append(law.step(x, v, f_meas, f_d(t)))
        w, u = pending.pop(0)
        for _ in range(SUBSTEPS):
            a = axis.alpha * w + (u - _force(axis, x, v)) / axis.m + axis.d
            v += h * a
            x += h * v
    return {key: np.array(value) for key, value in out.items()}

"""The gains rule: weights of the paper's shapes for a settling time (or a bandwidth) and a range of α.

:func:`propose` keeps the paper's shapes, ``Γθ,i = Gθ (p+1−i)/p``, ``Γw,j = Gw (m+1−j)/m``,
``K_I,i = c``, with ``Gθ = 150`` (the paper's; the gain depends only on ``Gw/Gθ``). It
writes the integral gain as ``κ = β σ₀ σ₁``: for the continuous-time loop
``s³ + α(σ₁s² + σ₀s + κ)``, Routh's condition is ``α > κ/(σ₀σ₁) = β``, so ``β`` is the
smallest tolerable ``α``. It then searches ``Gw`` from soft to stiff and takes the softest
whose loop (:mod:`.loop`), with the largest ``β`` (at most :data:`BETA_MAX` = 0.25) that keeps
``α_lo`` below ``α_min / margin``, is stable up to ``α_max · margin`` and settles within the
settling time (or reaches the bandwidth) at ``α = 1`` (:mod:`.response`). See
``docs/gains.md`` for the alternatives tried.

Units: Δt, times in s; frequencies in Hz; ``Γθ`` in 1/rad, ``Γw`` in s²/rad; ``α``, ``β``,
margins and ``K_I,i`` dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from ..config import ControllerConfig
from ..errors import GainsError, InfeasibleGainsError, positive_number
from .delay import Compensation
from .delay import spectral_radius as delay_radius
from .loop import LoopGains, loop_gains, spectral_radii
from .response import Analysis, analyse, bandwidth, settling_time

__all__ = [
    "GainSpec",
    "Proposal",
    "propose",
    "shaped_weights",
    "THETA_SCALE",
    "BETA_MAX",
]

#: ``Gθ``, the first prediction weight of the rule (the paper's 150) [1/rad].
THETA_SCALE = 150.0
#: The largest β the rule gives: a wider integral adds step overshoot faster than it removes ``d``.
BETA_MAX = 0.25


def shaped_weights(p: int, m: int, theta_scale: float, w_scale: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The paper's shapes: ``Γθ,i = Gθ (p+1−i)/p`` [1/rad], ``Γw,j = Gw (m+1−j)/m`` [s²/rad]."""
    return (
        tuple(theta_scale * (p - i) / p for i in range(p)),
        tuple(w_scale * (m - j) / m for j in range(m)),
    )


_positive = partial(positive_number, error=GainsError)


@dataclass(frozen=True)
class GainSpec:
    """What a control engineer asks of one joint's loop.

    Attributes:
        dt: control period Δt [s]; ``p``, ``m``: the horizons [steps], ``p ≥ m ≥ 1``.
        settling_time: 2 % settling time of a set-point step at α = 1 [s], at most; or
        bandwidth: the set-point loop's −3 dB bandwidth at α = 1 [Hz], at least (give one).
        alpha_min, alpha_max: the mass error factors to tolerate [1], ``alpha_min ≤ 1 ≤ alpha_max``.
        margin: the loop must stay stable for α in ``[alpha_min / margin, alpha_max · margin]`` [1, ≥ 1].
        delay: periods of input delay the loop must also be stable with over
            ``[alpha_min, alpha_max]``, 0 to 3 (``True`` reads 1).
        compensated: the laws compensate the delay (``[controller] delay``, :mod:`.delay`);
            ``False``: the loop of :mod:`.loop` on the late measurement.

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
    delay: int = 0
    compensated: bool = True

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
        d = int(self.delay) if isinstance(self.delay, bool) else self.delay
        if not isinstance(d, int) or not 0 <= d <= 3:
            raise GainsError("delay", f"must be a whole number of periods from 0 to 3, got {self.delay!r}")
        object.__setattr__(self, "delay", d)
        if not isinstance(self.compensated, bool):
            raise GainsError("compensated", f"must be true or false, got {self.compensated!r}")

    @property
    def delay_words(self) -> str:
        """The delay asked, in words (empty without one)."""
        if not self.delay:
            return ""
        periods = "one period" if self.delay == 1 else f"{self.delay} periods"
        return f"with {periods} of delay" + (", compensated" if self.compensated else ", not compensated")

    @classmethod
    def for_config(cls, cfg: ControllerConfig, **kwargs) -> "GainSpec":
        """A specification with a configuration's ``dt``, ``p`` and ``m``."""
        return cls(dt=cfg.controller.dt, p=cfg.controller.p, m=cfg.controller.m, **kwargs)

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
            f"stable for alpha in [{lo:.3g}, {hi:.3g}]" + (f"; {self.delay_words}" if self.delay else "")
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
        return cfg.replace(controller={"gamma_theta": self.gamma_theta, "gamma_w": self.gamma_w, "k_i": self.k_i})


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
        """Stable over the range with margin (and with the delay over the range, if asked)."""
        if not bool(np.all(spectral_radii(g, self.alphas, False) < 1.0)):
            return False
        s = self.spec
        if not s.delay:
            return True
        if not s.compensated and s.delay == 1:
            return bool(np.all(spectral_radii(g, self.delay_alphas, True) < 1.0))
        c = Compensation(s.delay, "model+integral" if s.compensated else "none")
        return all(delay_radius(g, c, a) < 1.0 for a in self.delay_alphas)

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
            + (f", {s.delay_words})" if s.delay else ")")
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
                reachable=self.fastest[0],
            )
        return InfeasibleGainsError(
            "bandwidth",
            f"{s.bandwidth:g} Hz is out of reach {where}: the widest-band gains of this rule reach "
            f"{self.fastest[0]:.3g} Hz; ask for at most that, a narrower alpha range, a smaller margin or a "
            "shorter period",
            reachable=self.fastest[0],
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

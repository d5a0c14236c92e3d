"""The experiments' desired trajectories: Scenario J (joint space) and Scenario F (task space).

Both as ``docs/paper-notes.md`` fixes them (the paper's Table 2 and Fig. 6(b) did not survive):

* **J**: ``θ_init = (0, −π/2, π/2, −π/2, −π/2, 0)`` rad to
  ``θ_end = θ_init + (π/3, −π/4, π/3, −π/6, π/4, π/6)`` rad by a fifth-order polynomial
  (zero velocity and acceleration at both ends) over 8 s, simulated 12 s.
* **F**: the letter F drawn by ``tool0`` in 20 s. ``T_init`` and ``T_end`` of eqs (75)-(76)
  with their rotations re-orthonormalised (nearest rotation, by SVD). The position runs
  from ``p0`` through ``p0 + (0.2, 0, 0)``, ``p0 + (0.2, 0.15, 0)``, back to
  ``p0 + (0.2, 0, 0)``, down to ``p0 + (0.1, 0, 0)`` and to ``p0 + (0.1, 0.1, 0)`` (the
  position of ``T_end``), straight segments each with its own fifth-order time scaling,
  durations proportional to length; the orientation follows the geodesic from ``R_init``
  to ``R_end`` with one fifth-order time scaling over the 20 s.

Units: s, rad, m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["quintic", "JointScenario", "PoseScenario", "scenario_j", "scenario_f", "T_INIT", "T_END", "F_SEED"]

#: Eq (75) as printed.
T_INIT_PRINTED = np.array(
    [
        [-0.0012, 0.0819, 0.9966, 0.5634],
        [0.9996, 0.0298, -0.0012, 0.0880],
        [-0.0298, 0.9962, -0.0819, 0.3075],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
#: Eq (76) as printed.
T_END_PRINTED = np.array(
    [
        [0.8780, -0.3517, 0.3248, 0.6634],
        [0.4102, 0.9024, -0.1319, 0.1880],
        [-0.2467, 0.2490, 0.9366, 0.3075],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
#: Seed of the inverse kinematics of ``T_init`` (elbow up).
F_SEED = np.array([0.0, -1.2, 1.5, -0.3, 1.57, 0.0])


def nearest_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation nearest ``R`` in the Frobenius norm (SVD), determinant +1."""
    u, _, vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def _orthonormalised(T: np.ndarray) -> np.ndarray:
    out = T.copy()
    out[:3, :3] = nearest_rotation(T[:3, :3])
    return out


T_INIT = _orthonormalised(T_INIT_PRINTED)
T_END = _orthonormalised(T_END_PRINTED)


def quintic(tau):
    """Fifth-order time scaling ``s = 10τ³ − 15τ⁴ + 6τ⁵`` on ``[0, 1]`` (clamped outside)."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


@dataclass(frozen=True)
class JointScenario:
    """A joint-space rest-to-rest motion ``θd(t)`` [rad], held after ``duration`` [s].

    The robot starts at rest at ``theta_init``, or at ``start_at`` if given.
    """

    name: str
    theta_init: np.ndarray
    theta_end: np.ndarray
    duration: float
    horizon: float  # simulated time [s]
    start_at: np.ndarray | None = None

    def at(self, t: float) -> np.ndarray:
        """Desired joint vector at time ``t`` [s]."""
        return self.theta_init + quintic(t / self.duration) * (self.theta_end - self.theta_init)

    def preview(self, t: float, dt: float, p: int) -> np.ndarray:
        """``θd(t + iΔt)``, ``i = 1…p``, as columns of an ``n × p`` array."""
        return np.column_stack([self.at(t + (i + 1) * dt) for i in range(p)])

    def velocity(self, t: float) -> np.ndarray:
        """``θ̇d(t)`` [rad/s], the quintic's derivative (zero outside the move)."""
        tau = t / self.duration
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / self.duration if 0.0 < tau < 1.0 else 0.0
        return ds * (self.theta_end - self.theta_init)

    def acceleration(self, t: float) -> np.ndarray:
        """``θ̈d(t)`` [rad/s²] (zero outside the move)."""
        tau = t / self.duration
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / self.duration**2 if 0.0 < tau < 1.0 else 0.0
        return dds * (self.theta_end - self.theta_init)

    @property
    def start(self) -> np.ndarray:
        """Joint vector the robot starts at, at rest [rad]."""
        return self.theta_init if self.start_at is None else self.start_at


def _hat(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _exp3(w):
    th = np.linalg.norm(w)
    if th < 1e-12:
        return np.eye(3) + _hat(w)
    k = _hat(w / th)
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k


def _log3(R):
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    th = np.arccos(c)
    if th < 1e-12:
        return np.zeros(3)
    return th / (2 * np.sin(th)) * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


@dataclass(frozen=True)
class PoseScenario:
    """A task-space motion ``T_d(t)`` (4×4, base frame): waypoints with quintic segments.

    Attributes:
        waypoints: positions [m], one row each; segment durations are proportional to length.
        R_init, R_end: orientations at 0 and ``duration``, joined by the geodesic.
        duration: motion time [s]; ``horizon``: simulated time [s]; ``start``: the joint
            vector the robot starts at, at rest [rad] (inverse kinematics of ``T_d(0)``).
    """

    name: str
    waypoints: np.ndarray
    R_init: np.ndarray
    R_end: np.ndarray
    duration: float
    horizon: float
    start: np.ndarray = field(repr=False)

    def __post_init__(self):
        lengths = np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)
        object.__setattr__(self, "_times", np.concatenate([[0.0], np.cumsum(lengths) / lengths.sum() * self.duration]))
        object.__setattr__(self, "_axis", _log3(self.R_init.T @ self.R_end))

    def position(self, t: float) -> np.ndarray:
        """Desired position [m] at time ``t`` [s]."""
        times = self._times
        t = min(max(t, 0.0), self.duration)
        seg = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
        s = quintic((t - times[seg]) / (times[seg + 1] - times[seg]))
        return self.waypoints[seg] + s * (self.waypoints[seg + 1] - self.waypoints[seg])

    def at(self, t: float) -> np.ndarray:
        """Desired pose ``T_d(t)`` (4×4) [m]."""
        T = np.eye(4)
        T[:3, :3] = self.R_init @ _exp3(quintic(t / self.duration) * self._axis)
        T[:3, 3] = self.position(t)
        return T

    def preview(self, t: float, dt: float, p: int) -> np.ndarray:
        """``T_d(t + iΔt)``, ``i = 1…p``, side by side: a ``4 × 4p`` array."""
        return np.hstack([self.at(t + (i + 1) * dt) for i in range(p)])


def scenario_j() -> JointScenario:
    """Scenario J of ``docs/paper-notes.md`` (Section IV-A)."""
    theta_init = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])
    delta = np.array([np.pi / 3, -np.pi / 4, np.pi / 3, -np.pi / 6, np.pi / 4, np.pi / 6])
    return JointScenario("J", theta_init, theta_init + delta, duration=8.0, horizon=12.0)


def scenario_f(inverse_kinematics) -> PoseScenario:
    """Scenario F of ``docs/paper-notes.md`` (Section IV-B).

    Args:
        inverse_kinematics: ``f(T, seed) -> (q, reached)``, e.g. the closed-form UR
            inverse kinematics, to find the start joint vector from :data:`F_SEED`.
    """
    p0 = T_INIT[:3, 3]
    offsets = [(0, 0, 0), (0.2, 0, 0), (0.2, 0.15, 0), (0.2, 0, 0), (0.1, 0, 0), (0.1, 0.1, 0)]
    waypoints = p0 + np.array(offsets, dtype=float)
    if np.abs(waypoints[-1] - T_END[:3, 3]).max() > 1e-12:  # pragma: no cover - the printed poses say so
        raise AssertionError("the F's last waypoint should be T_end's position")
    start, reached = inverse_kinematics(T_INIT, F_SEED)
    if not reached:  # pragma: no cover
        raise RuntimeError("T_init is out of reach of this robot")
    return PoseScenario("F", waypoints, T_INIT[:3, :3], T_END[:3, :3], 20.0, 20.0, np.asarray(start, dtype=float))

"""The loop a real arm closes: its delay, its sensors, its torque errors and its dropped commands.

A :class:`RobotLoop` stands between the closed loop (:func:`~.closed_loop.run`) and the
MuJoCo :class:`~.plant.Plant`, with the plant's interface, so that any controller runs in it
unchanged. What it does is a :class:`Loop`, named by a preset (:data:`PRESETS`) or read from a
TOML file's ``[loop]`` table (:func:`loop_from`):

* **delay**: the torque computed from the measurement at step ``k`` acts from step ``k + d``;
  before the first command arrives the robot applies zero torque;
* **encoders**: each measured position is rounded to a whole count of ``2π / counts_per_rev``;
* **velocity**, as the robot gives it: ``exact``; ``differentiated`` from the quantised
  positions and low-pass filtered (first order, ``velocity_cutoff`` Hz); or ``noisy``, the true
  velocity plus white noise of ``velocity_noise`` rad/s;
* **torque**: each joint's torque is scaled by a fixed gain drawn from ``1 ± gain_error`` and
  white noise of ``torque_noise`` N·m is added;
* **dropped commands**: each command is lost with probability ``drop_rate`` and the robot holds
  the last torque it received; ``abort_after`` in a row raise
  :class:`~mpci_codegen.errors.CommunicationAbortError`, as FCI does after 20;
* **a wrist force/torque sensor**, where the plant has a contact scene: white noise of
  ``force_noise`` N and ``moment_noise`` N·m on its reading (:meth:`RobotLoop.measure_wrench`);
* **the robot's gravity compensation** (``robot_gravity``): the robot adds ``g(θ)`` and the
  joints' friction of its own model (the controller's, without the plant's mismatch: the
  generated ``gravity`` function) to the torque it applies, as FCI and UR's ``direct_torque()``
  do; for laws built with ``[output] gravity = "excluded"``.

Everything random is drawn from one generator seeded with ``seed`` at every :meth:`RobotLoop.reset`:
a run is reproducible. The control period is the configuration's (``[controller] dt``), not the
loop's: ``fci`` is meant for 1 kHz configurations, ``rtde`` for 500 Hz, ``kortex`` (Kinova Gen3's 1 kHz
low-level mode, whose torque includes gravity) for 1 kHz.

Units: s, rad, rad/s, N·m, Hz.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from mpci_codegen.errors import CommunicationAbortError, ConfigError

__all__ = ["Loop", "PRESETS", "RobotLoop", "loop_from", "VELOCITIES"]

#: How the robot gives the joint velocity.
VELOCITIES = ("exact", "differentiated", "noisy")


def _number(name: str, value, low: float, high: float, what: str) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not low <= value <= high:
        raise ConfigError(f"loop.{name}", f"must be {what}, got {value!r}")
    return float(value)


def _integer(name: str, value, low: int, high: int | None, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low or (high is not None and value > high):
        raise ConfigError(f"loop.{name}", f"must be {what}, got {value!r}")
    return value


@dataclass(frozen=True)
class Loop:
    """What the robot's loop does to the measurement and the command (module docstring).

    Attributes:
        delay: actuation delay, whole control periods, 0 to 3.
        counts_per_rev: encoder counts per revolution (an integer >= 2), or ``None``: exact.
        velocity: ``"exact"``, ``"differentiated"`` or ``"noisy"`` (:data:`VELOCITIES`).
        velocity_cutoff: the differentiated velocity's low-pass cutoff [Hz], > 0.
        velocity_noise: the noisy velocity's standard deviation [rad/s], >= 0.
        torque_noise: white torque noise's standard deviation [N·m], >= 0.
        gain_error: each joint's torque gain is drawn from ``1 ± gain_error`` [-], 0 to 0.5.
        drop_rate: the probability that a command is lost [-], 0 <= drop_rate < 1.
        abort_after: consecutive lost commands that abort the run, >= 1.
        robot_gravity: whether the robot adds its own ``g(θ)`` to the command.
        force_noise, moment_noise: a wrist force/torque sensor's white noise on each force [N] and
            moment [N·m] (:meth:`RobotLoop.measure_wrench`), >= 0.
        seed: the generator's seed.
    """

    delay: int = 0
    counts_per_rev: int | None = None
    velocity: str = "exact"
    velocity_cutoff: float = 100.0
    velocity_noise: float = 0.0
    torque_noise: float = 0.0
    gain_error: float = 0.0
    drop_rate: float = 0.0
    abort_after: int = 20
    robot_gravity: bool = False
    force_noise: float = 0.0
    moment_noise: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        _integer("delay", self.delay, 0, 3, "a whole number of periods from 0 to 3")
        if self.counts_per_rev is not None:
            _integer("counts_per_rev", self.counts_per_rev, 2, None, "an integer >= 2 (counts per revolution)")
        if self.velocity not in VELOCITIES:
            raise ConfigError("loop.velocity", f"must be one of {', '.join(VELOCITIES)}, got {self.velocity!r}")
        _number("velocity_cutoff", self.velocity_cutoff, 1e-9, math.inf, "a number > 0 [Hz]")
        _number("velocity_noise", self.velocity_noise, 0.0, math.inf, "a number >= 0 [rad/s]")
        _number("torque_noise", self.torque_noise, 0.0, math.inf, "a number >= 0 [N·m]")
        _number("gain_error", self.gain_error, 0.0, 0.5, "a fraction from 0 to 0.5")
        _number("drop_rate", self.drop_rate, 0.0, 1.0 - 1e-12, "a probability, 0 <= drop_rate < 1")
        _integer("abort_after", self.abort_after, 1, None, "an integer >= 1 (consecutive dropped commands)")
        _number("force_noise", self.force_noise, 0.0, math.inf, "a number >= 0 [N]")
        _number("moment_noise", self.moment_noise, 0.0, math.inf, "a number >= 0 [N*m]")
        if not isinstance(self.robot_gravity, bool):
            raise ConfigError("loop.robot_gravity", f"must be true or false, got {self.robot_gravity!r}")
        _integer("seed", self.seed, 0, None, "an integer >= 0")

    @property
    def ideal(self) -> bool:
        """Whether the loop changes nothing: the plant as it is."""
        return self == Loop(seed=self.seed)


#: The named loops. ``fci``: Franka's FCI at 1 kHz (20-bit encoders, the velocity differentiated
#: and filtered at 100 Hz, 1 % of the commands lost, 20 in a row abort); ``rtde``: UR's
#: ``direct_torque()`` at 500 Hz (the controller's measured velocity with noise). Both: one
#: period of delay, ±5 % torque gain, the robot's gravity compensation. The noise levels
#: (0.05 N·m of torque, 18-bit UR encoders, 0.002 rad/s of velocity noise, a wrist sensor's
#: 0.05 N and 0.002 N·m) are assumptions of this project, not vendors' figures.
PRESETS: dict[str, Loop] = {
    "ideal": Loop(),
    "fci": Loop(
        delay=1,
        counts_per_rev=2**20,
        velocity="differentiated",
        velocity_cutoff=100.0,
        torque_noise=0.05,
        gain_error=0.05,
        drop_rate=0.01,
        robot_gravity=True,
        force_noise=0.05,
        moment_noise=0.002,
    ),
    "rtde": Loop(
        delay=1,
        counts_per_rev=2**18,
        velocity="noisy",
        velocity_noise=0.002,
        torque_noise=0.05,
        gain_error=0.05,
        drop_rate=0.01,
        robot_gravity=True,
        force_noise=0.05,
        moment_noise=0.002,
    ),
    "kortex": Loop(
        delay=1,
        counts_per_rev=2**20,
        velocity="noisy",
        velocity_noise=0.002,
        torque_noise=0.05,
        gain_error=0.05,
        drop_rate=0.01,
        force_noise=0.05,
        moment_noise=0.002,
    ),
}


def loop_from(value: str | Path | Loop) -> tuple[str, Loop]:
    """The loop's name and :class:`Loop` from a preset's name or a TOML file's ``[loop]`` table.

    The table's ``preset`` (default ``ideal``) is where it starts; its other keys replace the
    preset's values.
    """
    if isinstance(value, Loop):
        return "custom", value
    if str(value) in PRESETS:
        return str(value), PRESETS[str(value)]
    path = Path(value)
    if not path.is_file():
        choices = ", ".join(PRESETS)
        raise ConfigError("loop", f"must be one of {choices} or a TOML file with a [loop] table; got {value!r}")
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8")).get("loop")
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("loop", f"{path} is not valid TOML: {exc}") from exc
    known = [f.name for f in dataclasses.fields(Loop)]
    if not isinstance(table, dict):
        raise ConfigError("loop", f"{path} needs a [loop] table with keys among preset, {', '.join(known)}")
    table = dict(table)
    preset = table.pop("preset", "ideal")
    if preset not in PRESETS:
        raise ConfigError("loop.preset", f"must be one of {', '.join(PRESETS)}, got {preset!r}")
    for key in table:
        if key not in known:
            raise ConfigError(f"loop.{key}", f"unknown key: valid keys of [loop] are preset, {', '.join(known)}")
    return path.stem, dataclasses.replace(PRESETS[preset], **table)


class RobotLoop:
    """A :class:`~.plant.Plant` behind a robot's loop (module docstring), with the plant's interface.

    ``dt`` is the control period [s] (the loop's filter and finite difference need it). After a
    run, ``dropped`` counts the lost commands and ``longest_drop`` the longest run of them.
    """

    def __init__(self, plant, loop: Loop, dt: float):
        self.plant, self.loop, self.dt = plant, loop, float(dt)
        self._pin = plant.robot.model.createData() if loop.robot_gravity else None
        self.reset(plant.state()[0])

    def __getattr__(self, name):  # the plant's other members: robot, saturated, pose, hold, release...
        return getattr(self.plant, name)

    def reset(self, q0, dq0=None) -> None:
        """Start the plant at ``q0`` [rad]; the generator, the filter and the commands in flight anew."""
        self.plant.reset(q0, dq0)
        n, loop = self.plant.robot.n, self.loop
        self._rng = np.random.default_rng(loop.seed)
        self._rng_wrench = np.random.default_rng([loop.seed, 1])  # its own: the other draws stay as they were
        self.gain = 1.0 + self._rng.uniform(-loop.gain_error, loop.gain_error, n)
        self._flight = deque([np.zeros(n)] * loop.delay)
        self._held = np.zeros(n)
        self._run = 0
        self._q_last = None
        self._v = np.zeros(n)
        self.dropped = self.longest_drop = 0

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """The joint state as the robot reports it [rad, rad/s] (the plant's own noise included)."""
        q, dq = self.plant.measure()
        loop = self.loop
        if loop.counts_per_rev is not None:
            step = 2.0 * math.pi / loop.counts_per_rev
            q = np.round(q / step) * step
        if loop.velocity == "differentiated":
            if self._q_last is not None:
                alpha = 1.0 - math.exp(-2.0 * math.pi * loop.velocity_cutoff * self.dt)
                self._v = self._v + alpha * ((q - self._q_last) / self.dt - self._v)
            self._q_last = q
            dq = self._v.copy()
        elif loop.velocity == "noisy" and loop.velocity_noise:
            dq = dq + self._rng.normal(scale=loop.velocity_noise, size=dq.shape)
        return q, dq

    def measure_wrench(self) -> np.ndarray:
        """The wrist sensor's reading ``(f, m)`` [N, N·m] (``Plant.measure_wrench``) with the loop's noise."""
        w = self.plant.measure_wrench()
        noise = np.concatenate([np.full(3, self.loop.force_noise), np.full(3, self.loop.moment_noise)])
        return w + self._rng_wrench.normal(size=6) * noise if noise.any() else w

    def _arrived(self, tau: np.ndarray) -> np.ndarray:
        """The command the robot holds this period: the one sent ``delay`` periods ago, or the last on a drop."""
        lost = self.loop.drop_rate > 0 and self._rng.random() < self.loop.drop_rate
        self._flight.append(None if lost else tau.copy())
        got = self._flight.popleft()
        if got is None:
            self.dropped += 1
            self._run += 1
            self.longest_drop = max(self.longest_drop, self._run)
            if self._run >= self.loop.abort_after:
                raise CommunicationAbortError(self.plant.time, self._run, self.loop.abort_after)
        else:
            self._held, self._run = got, 0
        return self._held

    def apply(self, tau, duration: float) -> np.ndarray:
        """Send ``tau`` [N·m]; the robot holds what it has for ``duration`` [s].

        Returns the torque the motors applied (the plant's clipping included).
        """
        held = self._arrived(np.asarray(tau, dtype=float))
        motor = self.gain * held
        if self.loop.torque_noise:
            motor = motor + self._rng.normal(scale=self.loop.torque_noise, size=motor.shape)
        if self._pin is not None:  # the robot's own model, the controller's: g(θ) and the joints' friction
            q, dq = self.plant.state()
            robot = self.plant.robot
            motor = motor + pin.computeGeneralizedGravity(robot.model, self._pin, q)
            motor = motor + (robot.terms.torque(dq) if robot.terms is not None else 0.0)
        return self.plant.apply(motor, duration)

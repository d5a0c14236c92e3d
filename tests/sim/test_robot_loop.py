"""The robot's loop between the laws and the plant: delay, encoders, velocity, torque errors, drops."""

import dataclasses
import json
import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import ROOT, copy_generated
from mpci_codegen.sim.robot_loop import PRESETS, Loop, RobotLoop, loop_from

from mpci_codegen.cli import main as cli_main
from mpci_codegen.errors import CommunicationAbortError, ConfigError


class _Plant:
    """The plant's interface, exactly: a state set by hand, the torques it was given kept."""

    def __init__(self, robot):
        self.robot, self.time, self.applied = robot, 0.0, []
        self.q, self.dq = np.zeros(robot.n), np.zeros(robot.n)

    def reset(self, q0, dq0=None):
        self.q, self.dq, self.applied = np.array(q0, dtype=float), np.zeros(self.robot.n), []

    def state(self):
        return self.q.copy(), self.dq.copy()

    measure = state

    def apply(self, tau, duration):
        self.applied.append(np.array(tau))
        self.time += duration
        return np.array(tau)


def _sent(loop: RobotLoop, commands) -> np.ndarray:
    for tau in commands:
        loop.apply(tau, 0.001)
    return np.array(loop.plant.applied)


def _commands(n: int, steps: int) -> np.ndarray:
    return np.arange(1, steps + 1)[:, None] * np.ones(n)


def test_the_presets_and_a_table_that_starts_from_one(tmp_path):
    assert loop_from("fci") == ("fci", PRESETS["fci"]) and PRESETS["ideal"].ideal and not PRESETS["rtde"].ideal
    assert PRESETS["fci"].drop_rate == 0.01 and PRESETS["fci"].delay == 1 and PRESETS["fci"].robot_gravity
    table = tmp_path / "slow_link.toml"
    table.write_text('[loop]\npreset = "fci"\ndelay = 2\ndrop_rate = 0.0\n')
    name, loop = loop_from(table)
    assert name == "slow_link" and loop == dataclasses.replace(PRESETS["fci"], delay=2, drop_rate=0.0)
    table.write_text("[loop]\nlag = 2\n")
    with pytest.raises(ConfigError, match=r"^loop\.lag: unknown key: valid keys of \[loop\] are preset, delay"):
        loop_from(table)
    with pytest.raises(ConfigError, match=r"^loop: must be one of ideal, fci, rtde, kortex or a TOML file"):
        loop_from("franka")


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("delay", 4, "a whole number of periods from 0 to 3"),
        ("delay", 1.0, "a whole number of periods from 0 to 3"),
        ("counts_per_rev", 1, "an integer >= 2"),
        ("velocity", "filtered", "one of exact, differentiated, noisy"),
        ("velocity_cutoff", 0.0, "a number > 0 \\[Hz\\]"),
        ("torque_noise", -0.1, "a number >= 0 \\[N·m\\]"),
        ("gain_error", 0.6, "a fraction from 0 to 0.5"),
        ("drop_rate", 1.0, "a probability, 0 <= drop_rate < 1"),
        ("abort_after", 0, "an integer >= 1"),
        ("robot_gravity", 1, "true or false"),
    ],
)
def test_a_bad_value_names_its_key_and_what_would_do(key, value, message):
    with pytest.raises(ConfigError, match=rf"^loop\.{key}: must be {message}"):
        Loop(**{key: value})


def test_the_delay_acts_whole_periods_late_from_zero_torque(ur5):
    for delay in (0, 1, 3):
        applied = _sent(RobotLoop(_Plant(ur5), Loop(delay=delay), 0.001), _commands(ur5.n, 6))
        expected = np.vstack([np.zeros((delay, ur5.n)), _commands(ur5.n, 6 - delay)])
        np.testing.assert_array_equal(applied, expected)


def test_a_dropped_command_holds_the_last_and_a_run_of_them_aborts(ur5):
    loop = RobotLoop(_Plant(ur5), Loop(drop_rate=0.3, seed=4), 0.001)
    applied = _sent(loop, _commands(ur5.n, 400))[:, 0]
    kept = np.diff(applied) != 0
    assert loop.dropped == 400 - 1 - np.count_nonzero(kept) and 90 < loop.dropped < 150  # 30 % of 400
    assert np.all(np.diff(applied) >= 0) and set(np.diff(applied)) - {0.0} <= set(range(1, loop.longest_drop + 2))
    loop = RobotLoop(_Plant(ur5), Loop(drop_rate=0.9, abort_after=3, seed=1), 0.001)
    with pytest.raises(CommunicationAbortError, match=r"3 consecutive commands dropped \(the loop aborts at 3\)"):
        _sent(loop, _commands(ur5.n, 400))


def test_encoders_round_to_a_count_and_the_differentiated_velocity_follows_a_ramp(ur5):
    plant = _Plant(ur5)
    loop = RobotLoop(plant, Loop(counts_per_rev=2**16, velocity="differentiated", velocity_cutoff=50.0), 0.001)
    count = 2 * math.pi / 2**16
    speed = np.linspace(0.1, 0.6, ur5.n)
    for k in range(400):
        plant.q = 0.3 + speed * k * 0.001
        q, dq = loop.measure()
        assert np.all(np.abs(q - plant.q) <= count / 2 + 1e-15)
        np.testing.assert_allclose(q / count, np.round(q / count), atol=1e-6)
    np.testing.assert_allclose(dq, speed, atol=2 * count / 0.001 * (1 - math.exp(-2 * math.pi * 50 * 0.001)))


def test_the_gain_error_the_noise_and_the_robots_gravity(ur5):
    loop = Loop(gain_error=0.05, torque_noise=0.1, robot_gravity=True, seed=7)
    q0 = np.linspace(-1.0, 1.0, ur5.n)
    first = RobotLoop(_Plant(ur5), loop, 0.001)
    first.reset(q0)
    applied = _sent(first, np.ones((2000, ur5.n)))
    gravity = pin.computeGeneralizedGravity(ur5.model, ur5.model.createData(), q0)
    assert np.all(np.abs(first.gain - 1) <= 0.05) and np.ptp(first.gain) > 0.01
    np.testing.assert_allclose(applied.mean(axis=0), first.gain + gravity, atol=4 * 0.1 / math.sqrt(2000))
    np.testing.assert_allclose(applied.std(axis=0), 0.1, rtol=0.1)
    again = RobotLoop(_Plant(ur5), loop, 0.001)
    again.reset(q0)
    np.testing.assert_array_equal(_sent(again, np.ones((2000, ur5.n))), applied)  # seeded: the same run


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_simulate_runs_a_law_in_a_robots_loop(tmp_path, cache, monkeypatch, capsys):
    monkeypatch.setenv("MPCI_CACHE_DIR", str(cache))
    copy_generated(tmp_path / "gen")
    table = tmp_path / "drops.toml"
    table.write_text('[loop]\npreset = "rtde"\nrobot_gravity = false\ndrop_rate = 0.05\n')
    argv = ["simulate", "--config", str(ROOT / "mpci_codegen/configs/ur5.toml"), "--law", "joint_mpci",
            "--duration", "2.0", "--loop", str(table), "--generated", str(tmp_path / "gen"), "--out", str(tmp_path)]  # fmt: skip
    assert cli_main(argv) == 0
    assert "plant nominal, loop drops" in capsys.readouterr().out
    data = json.loads((tmp_path / "simulate_ur5_joint_nominal_drops.json").read_text())
    assert data["loop"]["drop_rate"] == 0.05 and data["loop"]["name"] == "drops"
    assert 1 <= data["laws"]["MPC-I"]["dropped_commands"] <= 15  # 5 % of 80 periods
    assert max(np.abs(data["laws"]["MPC-I"]["final_error_deg"])) < 1.0
    assert cli_main([*argv[:-4], "--loop", "fci", *argv[-4:]]) == 2
    assert "loop.robot_gravity: the loop 'fci' adds the robot's own gravity compensation" in capsys.readouterr().err


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_a_law_without_gravity_in_a_robot_that_adds_it_is_the_law_with_gravity(tmp_path, cache, monkeypatch):
    from mpci_codegen.sim.simulate import simulate

    from mpci_codegen.config import default_config
    from mpci_codegen.emit.generate import emit

    monkeypatch.setenv("MPCI_CACHE_DIR", str(cache))
    included = default_config()
    excluded = included.replace(output={"gravity": "excluded"})
    copy_generated(tmp_path / "inc")
    emit(excluded, tmp_path / "exc")
    table = tmp_path / "compensating.toml"
    table.write_text("[loop]\nrobot_gravity = true\n")
    run = dict(scenario="joint", plant="mismatch", out=None, duration=1.5, laws=["joint_mpci", "joint_mpci_qp"])
    a = simulate(included, generated=tmp_path / "inc", **run)
    b = simulate(excluded, generated=tmp_path / "exc", loop=table, **run)
    for label, trace in a.traces.items():
        np.testing.assert_allclose(b.traces[label].q, trace.q, rtol=0, atol=1e-9)
        gravity = trace.tau - b.traces[label].tau  # what the robot added: g(θ) of the measured θ
        assert np.abs(gravity[:, 1]).min() > 1.0
    with pytest.raises(ConfigError, match=r"laws exclude gravity .* and the loop 'ideal' does not add it"):
        simulate(excluded, generated=tmp_path / "exc", **run)


@pytest.mark.slow  # over a second: the full suite runs it, the one-minute loop does not
def test_simulate_records_an_aborted_law_and_runs_the_next(tmp_path, monkeypatch):
    """A loop that loses every other command aborts each law's run: the result says so per law, nothing raises."""
    from mpci_codegen.sim.simulate import simulate

    from mpci_codegen.config import default_config

    monkeypatch.setenv("MPCI_CACHE_DIR", str(tmp_path / "cache"))
    copy_generated(tmp_path / "generated")
    lossy = tmp_path / "lossy.toml"
    lossy.write_text("[loop]\ndrop_rate = 0.9\nabort_after = 3\nseed = 2\n")
    result = simulate(
        default_config(),
        generated=tmp_path / "generated",
        out=None,
        duration=1.0,
        laws=["joint_mpc", "joint_mpci"],
        loop=lossy,
    )
    for label in ("MPC", "MPC-I"):
        m = result.metrics[label]
        assert (
            m["aborted"].startswith("the robot aborted the motion at t = ") and "3 consecutive commands" in m["aborted"]
        )
        assert m["longest_drop"] == 3 and label not in result.traces
    assert "aborted:" in result.summary()

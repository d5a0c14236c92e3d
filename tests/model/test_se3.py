"""SE(3) logarithm and inverse in CasADi against Pinocchio and against the known exponent."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from mpci_codegen.model import se3

ANGLES = [
    0.0,
    1e-12,
    1e-9,
    1e-7,
    0.99e-4,
    1.01e-4,
    1e-3,
    0.99e-2,
    1.01e-2,
    0.3,
    1.0,
    2.0,
    2.99,
    3.01,
    np.pi - 1e-3,
    np.pi - 1e-6,
]


@pytest.fixture(scope="module")
def fns():
    T = ca.SX.sym("T", 4, 4)
    Ta, Tb = ca.SX.sym("Ta", 4, 4), ca.SX.sym("Tb", 4, 4)
    R, p = se3.split(T)
    rel = se3.relative(*se3.split(Ta), *se3.split(Tb))
    return {
        "log6": ca.Function("log6", [T], [se3.log6(R, p)]),
        "inverse": ca.Function("inv", [T], [se3.pose_of(*se3.inverse(R, p))]),
        "relative": ca.Function("rel", [Ta, Tb], [se3.pose_of(*rel)]),
    }


def _random_motion(rng, angle):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return axis * angle, rng.normal(size=3)


@pytest.mark.parametrize("angle", ANGLES)
def test_log6_matches_pinocchio_and_the_exponent(fns, angle):
    rng = np.random.default_rng(int(angle * 1e6) % 2**32)
    worst_pin = worst_truth = 0.0
    for _ in range(100):
        omega, v = _random_motion(rng, angle)
        M = pin.exp6(pin.Motion(v, omega))
        got = np.array(fns["log6"](M.homogeneous)).ravel()
        log = pin.log6(M)
        worst_pin = max(worst_pin, np.abs(got - np.r_[log.angular, log.linear]).max())
        worst_truth = max(worst_truth, np.abs(got - np.r_[omega, v]).max())
    assert worst_truth <= 1e-12
    assert worst_pin <= 1e-12


def test_log6_of_identity_is_zero_without_nan(fns):
    assert np.array_equal(np.array(fns["log6"](np.eye(4))).ravel(), np.zeros(6))


def test_log6_exp_round_trip_random_poses(fns):
    for _ in range(200):
        M = pin.SE3.Random()
        S = np.array(fns["log6"](M.homogeneous)).ravel()
        assert np.abs(pin.exp6(pin.Motion(S[3:], S[:3])).homogeneous - M.homogeneous).max() <= 1e-12


def test_inverse_and_relative(fns):
    for _ in range(50):
        a, b = pin.SE3.Random(), pin.SE3.Random()
        assert np.abs(np.array(fns["inverse"](a.homogeneous)) - a.inverse().homogeneous).max() <= 1e-15
        want = (a.inverse() * b).homogeneous
        assert np.abs(np.array(fns["relative"](a.homogeneous, b.homogeneous)) - want).max() <= 1e-15


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9, 1e-4, 0.5, 3.0, np.pi - 1e-3, np.pi - 1e-6])
def test_log6_without_near_pi_branch_as_documented(angle):
    """The NIK's logarithm drops the near-π branch: within 1e-12 up to π − 1e-3 rad, 1e-9 at π − 1e-6."""
    T = ca.SX.sym("T", 4, 4)
    f = ca.Function("log6", [T], [se3.log6(*se3.split(T), near_pi=False)])
    rng = np.random.default_rng(3)
    for _ in range(100):
        omega, v = _random_motion(rng, angle)
        got = np.array(f(pin.exp6(pin.Motion(v, omega)).homogeneous)).ravel()
        assert np.abs(got - np.r_[omega, v]).max() <= (1e-12 if angle <= np.pi - 1e-3 else 1e-9)

"""``[limits]`` of the configuration and the constrained plan's limits it gives with ``[safety]``."""

import numpy as np
import pytest

from mpci_codegen.config import ControllerConfig, default_config
from mpci_codegen.errors import ConfigError, InputError
from mpci_codegen.limit_kinds import COLUMNS, LIMIT_KINDS, active_names, c_defines, column
from mpci_codegen.limit_kinds import COLUMNS as LIMIT_COLUMNS
from mpci_codegen.limits import PlanLimits, plan_limits


def test_defaults_come_from_the_urdf(ur5):
    lim = plan_limits(default_config(), ur5)
    assert lim.n == 6 and lim.as_array().shape == (6, len(LIMIT_COLUMNS))
    assert np.array_equal(lim.q_min, ur5.lower) and np.array_equal(lim.q_max, ur5.upper)
    assert np.array_equal(lim.v_max, ur5.velocity_limit) and np.all(np.isinf(lim.a_max))
    assert np.array_equal(lim.tau_max, ur5.effort_limit)
    assert np.all(ur5.velocity_limit > 3.0)  # the UR5's URDF gives 3.15 and 3.2 rad/s


def test_numbers_lists_and_none(ur5):
    cfg = default_config().replace(
        limits={"v_max": 1.0, "a_max": [8.0, 8.0, 8.0, 4.0, 4.0, 4.0]}, safety={"joint_limits": "none"}
    )
    lim = plan_limits(cfg, ur5)
    assert np.all(lim.v_max == 1.0) and list(lim.a_max) == [8.0, 8.0, 8.0, 4.0, 4.0, 4.0]
    assert np.all(np.isinf(lim.q_min)) and np.all(np.isinf(lim.q_max))
    assert np.all(np.isinf(plan_limits(cfg.replace(limits={"v_max": "none"}), ur5).v_max))


def test_the_limit_kinds_are_one_table():
    assert COLUMNS == ("q_min", "q_max", "v_max", "a_max", "tau_max", "j_max", "tau_rate_max")
    assert [k.bit for k in LIMIT_KINDS] == [1, 2, 4, 8, 16, 32] and column("v_max") == 2
    assert active_names(1 | 8 | 32) == ("position", "torque", "torque_rate")
    defines = c_defines("mpci_ur5")
    assert "#define MPCI_UR5_ACTIVE_ACCELERATION 4\n" in defines and defines.count("#define") == len(LIMIT_KINDS)
    with pytest.raises(KeyError, match="no limit column 'jerk': the columns are q_min, q_max"):
        column("jerk")


def test_plan_limits_round_trip_and_replace(ur5):
    lim = plan_limits(default_config().replace(limits={"v_max": 1.0}), ur5)
    assert np.array_equal(PlanLimits.of(lim.as_array()).as_array(), lim.as_array()) and PlanLimits.of(lim) is lim
    slower = lim.replace(v_max=0.5)
    assert np.all(slower.v_max == 0.5) and np.all(lim.v_max == 1.0)  # a copy: the original is unchanged
    one = lim.replace(joint=3, q_max=0.1)
    assert one.q_max[3] == 0.1 and np.array_equal(np.delete(one.q_max, 3), np.delete(lim.q_max, 3))
    with pytest.raises(ValueError):
        lim.q_max[0] = 1.0  # read-only: the limits change only through a new PlanLimits


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"v_max": 0.0}, "limits: v_max of joint 1 is 0: it must be > 0 (inf for none)"),
        ({"q_min": np.inf}, "limits: q_min of joint 1 is inf: use -inf for no limit"),
        ({"a_max": np.nan}, "limits: a_max of joint 1 is NaN: give a number, or inf for no limit"),
        ({"tau_max": -1.0}, "limits: tau_max of joint 1 is -1: it must be > 0 (inf for none)"),
        ({"j_max": 0.0}, "limits: j_max of joint 1 is 0: it must be > 0 (inf for none)"),
        ({"tau_rate_max": np.nan}, "limits: tau_rate_max of joint 1 is NaN: give a number, or inf for no limit"),
        (
            {"jerk": 1.0},
            "PlanLimits has no column 'jerk': the columns are q_min, q_max, v_max, a_max, tau_max, j_max, tau_rate_max",
        ),
    ],
)
def test_bad_plan_limits_name_the_joint_and_column(ur5, change, message):
    lim = plan_limits(default_config(), ur5)
    with pytest.raises(InputError) as err:
        lim.replace(**change)
    assert str(err.value) == message
    with pytest.raises(InputError, match=r"limits must have shape \(6, 7\)"):
        PlanLimits.of(np.zeros((6, 4)), 6)
    assert ControllerConfig.from_dict({"limits": {"v_max": 0.5}}).limits.v_max == 0.5


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            {"v_max": 0},
            'limits.v_max: is 0: limits must be finite numbers > 0 ("urdf" or "none", a number > 0 or a list of one per joint)',
        ),
        (
            {"v_max": "fast"},
            'limits.v_max: must be "urdf" or "none", a number > 0 or a list of one per joint, got \'fast\'',
        ),
        ({"a_max": "urdf"}, "limits.a_max: must be \"none\", a number > 0 or a list of one per joint, got 'urdf'"),
        (
            {"a_max": [1.0, float("nan")]},
            'limits.a_max: value 2 is nan: limits must be finite numbers > 0 ("none", a number > 0 or a list of one per joint)',
        ),
        ({"a_max": []}, 'limits.a_max: must be "none", a number > 0 or a list of one per joint, got an empty list'),
        (
            {"j_max": -1},
            'limits.j_max: is -1: limits must be finite numbers > 0 ("none", a number > 0 or a list of one per joint)',
        ),
        (
            {"jerk": 1.0},
            "limits.jerk: unknown key: valid keys of [limits] are v_max, a_max, j_max, tau_rate_max, max_iter, "
            "identify, braking",
        ),
    ],
)
def test_bad_limits_table(table, message):
    with pytest.raises(ConfigError) as err:
        ControllerConfig.from_dict({"limits": table})
    assert str(err.value) == message


def test_a_list_of_the_wrong_length_is_refused_for_the_robot(ur5):
    with pytest.raises(ConfigError) as err:
        plan_limits(default_config().replace(limits={"a_max": [1.0, 2.0]}), ur5)
    assert str(err.value).startswith("limits.a_max: has 2 values, the robot has 6 joints (shoulder_pan_joint,")

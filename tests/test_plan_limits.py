"""``[limits]`` of the configuration and the constrained plan's limits it gives with ``[safety]``."""

import numpy as np
import pytest

from mpci_codegen.config import ControllerConfig, default_config
from mpci_codegen.errors import ConfigError
from mpci_codegen.limits import plan_limits


def test_defaults_come_from_the_urdf(ur5):
    lim = plan_limits(default_config(), ur5)
    assert lim.shape == (6, 5)
    assert np.array_equal(lim[:, 0], ur5.lower) and np.array_equal(lim[:, 1], ur5.upper)
    assert np.array_equal(lim[:, 2], ur5.velocity_limit) and np.all(np.isinf(lim[:, 3]))
    assert np.array_equal(lim[:, 4], ur5.effort_limit)
    assert np.all(ur5.velocity_limit > 3.0)  # the UR5's URDF gives 3.15 and 3.2 rad/s


def test_numbers_lists_and_none(ur5):
    cfg = default_config().replace(v_max=1.0, a_max=[8.0, 8.0, 8.0, 4.0, 4.0, 4.0], joint_limits="none")
    lim = plan_limits(cfg, ur5)
    assert np.all(lim[:, 2] == 1.0) and list(lim[:, 3]) == [8.0, 8.0, 8.0, 4.0, 4.0, 4.0]
    assert np.all(np.isinf(lim[:, :2])) and np.all(np.isinf(plan_limits(cfg.replace(v_max="none"), ur5)[:, 2]))
    assert ControllerConfig.from_dict({"limits": {"v_max": 0.5}}).v_max == 0.5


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
        ({"j_max": 1.0}, "limits.j_max: unknown key: valid keys of [limits] are v_max, a_max"),
    ],
)
def test_bad_limits_table(table, message):
    with pytest.raises(ConfigError) as err:
        ControllerConfig.from_dict({"limits": table})
    assert str(err.value) == message


def test_a_list_of_the_wrong_length_is_refused_for_the_robot(ur5):
    with pytest.raises(ConfigError) as err:
        plan_limits(default_config().replace(a_max=[1.0, 2.0]), ur5)
    assert str(err.value).startswith("limits.a_max: has 2 values, the robot has 6 joints (shoulder_pan_joint,")

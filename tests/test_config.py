"""Configuration: the default file reproduces Section IV-A; every bad value is refused by name."""

from dataclasses import fields

import pytest

from mpci_codegen.config import SECTIONS, ControllerConfig, default_config, load_config
from mpci_codegen.errors import ConfigError
from mpci_codegen.laws import law_names


def test_default_is_the_papers_section_iv_a():
    cfg = default_config()
    assert (cfg.robot.name, cfg.robot.frame, cfg.controller.dt, cfg.controller.p, cfg.controller.m) == (
        "ur5",
        "tool0",
        0.025,
        5,
        5,
    )
    assert cfg.controller.gamma_theta == (150, 120, 90, 60, 30)
    assert cfg.controller.gamma_w == (0.5, 0.4, 0.3, 0.2, 0.1)
    assert cfg.controller.k_i == (0.003,) * 5
    assert cfg.controller.half_step is True


def test_round_trip_through_dict():
    cfg = default_config()
    assert ControllerConfig.from_dict(cfg.to_dict()) == cfg


#: The table of each key these tests change (``damping``: the task's λ, the robot's is ``[robot] damping``).
_TABLE = {f.name: table for table, cls in SECTIONS.items() for f in fields(cls)} | {"damping": "task"}


def _err(**changes):
    """The message of the ConfigError that changing these keys (each in its table) raises."""
    tables: dict = {}
    for key, value in changes.items():
        tables.setdefault(_TABLE[key], {})[key] = value
    with pytest.raises(ConfigError) as exc:
        default_config().replace(**tables)
    return str(exc.value)


def test_p_less_than_m():
    assert _err(p=3, m=4, gamma_theta=[1, 1, 1], k_i=[0, 0, 0], gamma_w=[1] * 4) == (
        "controller.p: the prediction horizon p=3 must be >= the control horizon m=4"
    )


@pytest.mark.parametrize("dt", [0, -0.01, float("nan"), float("inf"), "0.025", True])
def test_dt_must_be_positive(dt):
    assert _err(dt=dt) == f"controller.dt: must be a finite number > 0 [s], got {dt!r}"


def test_horizon_must_be_integer():
    assert _err(m=0) == "controller.m: must be an integer >= 1 [steps], got 0"
    assert _err(p=5.0) == "controller.p: must be an integer >= 1 [steps], got 5.0"


def test_negative_weight():
    assert _err(gamma_w=[0.5, -0.4, 0.3, 0.2, 0.1]) == (
        "controller.gamma_w: value 2 is -0.4: weights must be finite numbers >= 0"
    )


def test_wrong_length_weights():
    assert _err(gamma_theta=[150, 120, 90]) == ("controller.gamma_theta: has 3 values, needs 5 (one per step, p=5)")
    assert _err(gamma_w=[1] * 6) == "controller.gamma_w: has 6 values, needs 5 (one per step, m=5)"
    assert _err(k_i=0.003) == ("controller.k_i: must be a list of 5 numbers (one per step, p=5), got 0.003")


def test_all_zero_gamma_theta():
    assert (
        _err(gamma_theta=[0] * 5) == "controller.gamma_theta: all weights are zero: the controller would track nothing"
    )


def test_singular_h():
    from mpci_codegen.control.joint import joint_gains

    cfg = default_config().replace(controller={"p": 2, "m": 2, "gamma_theta": [1, 0], "gamma_w": [0, 0], "k_i": [0, 0]})
    with pytest.raises(ConfigError) as exc:  # refused where H is built: by every law and the gains' analysis
        joint_gains(cfg)
    msg = str(exc.value)
    assert msg.startswith("controller.gamma_theta, controller.gamma_w: H = AᵀΓθᵀΓθA + ΓwᵀΓw (eq 26) is singular")
    assert msg.endswith("give every gamma_w a positive weight, or gamma_theta positive weights on the last steps")


def test_gamma_w_zero_is_fine_when_h_is_regular():
    assert default_config().replace(controller={"gamma_w": [0] * 5}).controller.gamma_w == (0.0,) * 5


def test_bad_prefix_and_half_step():
    assert _err(prefix="9lives") == (
        "output.prefix: must be a C identifier (letters, digits, '_', not starting with a digit), got '9lives'"
    )
    assert _err(half_step="yes") == "controller.half_step: must be true or false, got 'yes'"


def test_robot_xor_urdf():
    assert _err(name=None) == (
        "robot: give exactly one of robot.name (a known robot), robot.urdf (a URDF file) and robot.mjcf (an MJCF file)"
    )


def test_unknown_key_in_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[robot]\nname = "ur5"\n[controller]\ndt = 0.025\nhorizon = 5\n')
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    assert str(exc.value) == (
        "controller.horizon: unknown key: valid keys of [controller] are dt, p, m, gamma_theta, gamma_w, k_i, half_step, "
        "delay"
    )


def test_unknown_table(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[robots]\nname = "ur5"\n')
    with pytest.raises(
        ConfigError,
        match=r"^robots: unknown table in .*c\.toml: valid tables are robot, controller, task, safety, limits, baselines, output$",
    ):
        load_config(path)


def test_malformed_toml(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[controller]\ndt = = 0.025\n")
    with pytest.raises(ConfigError, match=r"c\.toml is not valid TOML: .*line 2"):
        load_config(path)


def test_missing_file(tmp_path):
    with pytest.raises(
        ConfigError, match=r"^cannot read the configuration file .*none\.toml: No such file or directory$"
    ):
        load_config(tmp_path / "none.toml")


def test_relative_urdf_is_relative_to_the_file(tmp_path):
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "c.toml"
    path.write_text('[robot]\nurdf = "arm.urdf"\nframe = "tool0"\n')
    cfg = load_config(path)
    assert cfg.robot.urdf == str((tmp_path / "sub" / "arm.urdf").resolve()) and cfg.robot.name is None
    assert cfg.output.prefix == "mpci_arm"


def test_task_and_output_options():
    cfg = default_config()
    # the default file emits every law of the registry but gravity, which [output] gravity = "excluded" adds
    assert cfg.output.laws == tuple(law for law in law_names() if law != "gravity")
    excluded = cfg.replace(output={"gravity": "excluded"})
    assert "gravity" in excluded.casadi_laws and "gravity" not in cfg.casadi_laws
    assert _err(gravity="none") == 'output.gravity: must be "included" or "excluded", got \'none\''

    assert _err(damping=0) == "task.damping: must be a finite number > 0, got 0"
    assert _err(laws=["rnea", "ik"]) == (
        "output.laws: 'ik' is not a law: the laws are rnea, fk, dynamics, gravity, nik_preview, joint_mpc, "
        "joint_mpci, task_nik, task_ik, ident_terms, ct_pd, ct_pid, joint_impedance, joint_mpci_qp, task_nik_qp"
    )
    assert _err(laws=["fk", "fk"]) == "output.laws: lists a function twice: ['fk', 'fk']"
    assert default_config().replace(output={"laws": ["task_ik", "rnea"]}).output.laws == (
        "rnea",
        "task_ik",
    )  # emitted in canonical order
    qp_only = default_config().replace(output={"laws": ["task_nik_qp"]})
    assert qp_only.constrained_laws == ("task_nik_qp",)
    assert qp_only.casadi_laws == ("rnea", "dynamics", "nik_preview", "ident_terms")  # the functions its C calls

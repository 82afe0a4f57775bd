"""Presets load; bad config files are rejected with the key, the value and the reason."""

from importlib import resources

import numpy as np
import pytest

from omnisoccer.core import (
    ConfigError,
    FieldGeometry,
    Pose,
    field_presets,
    load_field,
    load_robot,
    robot_presets,
    wrap_pi,
)
from omnisoccer.core.config import SimConfig, load_sim


def test_presets_are_listed():
    assert field_presets() == ["msl2024", "persia2003"]
    assert robot_presets() == ["diff2", "omni3", "omni3-onehead"]


@pytest.mark.parametrize("name", ["persia2003", "msl2024"])
def test_field_presets_match_the_league_numbers(name):
    f = load_field(name)
    expected = {"persia2003": (12.0, 8.0, 2.0, 4), "msl2024": (22.0, 14.0, 2.4, 5)}[name]
    assert (f.length, f.width, f.goal.inner_width, f.robots_per_team) == expected


def test_onehead_inherits_everything_but_the_kickers():
    omni, one = load_robot("omni3"), load_robot("omni3-onehead")
    assert omni.kickers.angles_deg == [0.0, 120.0, 240.0]
    assert one.kickers.angles_deg == [0.0]
    assert one.motor == omni.motor and one.wheels == omni.wheels


def test_diff2_is_a_differential_drive():
    d = load_robot("diff2")
    assert d.drive == "diff" and d.wheels.lateral == "fixed" and len(d.wheels.angles_deg) == 2


def test_bad_value_names_file_key_value_and_reason(tmp_path):
    p = tmp_path / "bad.toml"
    text = resources.files("omnisoccer.core.presets").joinpath("robot-omni3.toml").read_text()
    p.write_text(text.replace("radius = 0.04", "radius = -0.04"))
    with pytest.raises(ConfigError) as err:
        load_robot(p)
    msg = str(err.value)
    assert (
        "bad.toml" in msg and "wheels.radius" in msg and "-0.04" in msg and "greater than 0" in msg
    )


def test_unknown_key_and_broken_toml_are_rejected(tmp_path):
    p = tmp_path / "typo.toml"
    p.write_text('name = "x"\nlenght = 12\n')
    with pytest.raises(ConfigError, match="lenght"):
        load_field(p)
    p.write_text("name = [unclosed\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_field(p)
    with pytest.raises(ConfigError, match="no robot preset named 'omni9'"):
        load_robot("omni9")


def test_sim_rates_must_divide(tmp_path):
    p = tmp_path / "sim.toml"
    p.write_text("physics_hz = 500\ncontrol_hz = 200\n")
    with pytest.raises(ConfigError, match="must divide"):
        load_sim(p)
    assert SimConfig().physics_hz % SimConfig().control_hz == 0


def test_wrap_pi_and_pose_frames():
    assert wrap_pi(np.pi) == pytest.approx(np.pi)
    assert wrap_pi(-np.pi) == pytest.approx(np.pi)
    assert wrap_pi(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    pose = Pose(1.0, 2.0, np.pi / 2)
    np.testing.assert_allclose(pose.point_to_rcs([1.0, 3.0]), [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(pose.point_to_fcs([1.0, 0.0]), [1.0, 3.0], atol=1e-12)


def test_field_lines_distance():
    g = FieldGeometry(load_field("persia2003"))
    # On the halfway line, on the centre circle, 0.5 m inside the touch line.
    d = g.distance_to_lines([[0.0, 3.0], [1.0, 0.0], [3.0, 3.5]])
    np.testing.assert_allclose(d, [0.0, 0.0, 0.5], atol=1e-9)
    pts = g.line_points(0.05)
    assert np.max(g.distance_to_lines(pts)) < 1e-9
    posts = g.goal_posts(1)
    assert posts[0, 1] < 0 < posts[1, 1] and np.all(posts[:, 0] == 6.0)


def test_a_preset_read_twice_is_parsed_once_and_handed_out_fresh(tmp_path):
    """Presets are parsed once per text (an environment reads them every episode); a caller
    changing its dict changes neither the next read nor the parse kept."""
    from omnisoccer.core import config

    path = tmp_path / "robot-mine.toml"
    path.write_text('base = "omni3"\nname = "mine"\nmass = 31.0\n[wheels]\nfriction = 0.7\n')
    first = config.load_toml(path)
    first["wheels"]["friction"] = -1.0
    first.pop("base")
    second = config.load_toml(path)
    assert second == {"base": "omni3", "name": "mine", "mass": 31.0, "wheels": {"friction": 0.7}}
    robot = load_robot(path)
    assert (robot.name, robot.mass, robot.wheels.friction) == ("mine", 31.0, 0.7)
    assert robot == load_robot(path) and load_robot("omni3").wheels.friction == 0.8

"""Realism profiles: the shipped presets load, inherit, and bad values are refused by name."""

from __future__ import annotations

import math

import pytest

from omnisoccer.core.config import ConfigError
from omnisoccer.core.realism import load_realism, realism_presets


def test_shipped_profiles():
    assert {"ideal", "realistic", "harsh"} <= set(realism_presets())
    ideal, real, harsh = (load_realism(n) for n in ("ideal", "realistic", "harsh"))
    assert ideal.is_ideal and not real.is_ideal and not harsh.is_ideal
    assert real.detections.ball_sigma_poly_m == (0.01, -0.01, 0.039)  # CAMBADA's law
    assert real.detections.bearing_sigma_deg == 1.0
    # harsh names realistic as its base: what it does not override, it inherits
    assert harsh.systematic.camera_height_m == real.systematic.camera_height_m
    assert harsh.detections.bearing_sigma_deg == 2 * real.detections.bearing_sigma_deg
    assert harsh.motion.actuation_delay_s[1] > real.motion.actuation_delay_s[1]


def refusal(tmp_path, body: str) -> tuple[str, str]:
    """Load a profile of ``body`` that must be refused: its path and the error's message."""
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\n' + body)
    with pytest.raises(ConfigError) as err:
        load_realism(path)
    return str(path), str(err.value)


@pytest.mark.parametrize(
    ("body", "key", "reason"),
    [
        ("[detections]\nwrong_key = 1.0\n", "detections.wrong_key", "Extra inputs"),
        ("[detections]\nbearing_sigma_deg = -1.0\n", "detections.bearing_sigma_deg", "greater"),
        ("[detections]\nball_miss_near = 1.5\n", "detections.ball_miss_near", "less than"),
        ("[network]\nloss = 2.0\n", "network.loss", "less than"),
        ("[motion]\nactuation_delay_s = [0.1, 0.05]\n", "motion", "min <= max"),
        ("[detections]\nball_sigma_poly_m = [0.0, -0.1, 0.05]\n", "detections", "positive"),
    ],
)
def test_malformed_profile_is_refused_with_key_value_and_reason(tmp_path, body, key, reason):
    path, msg = refusal(tmp_path, body)
    assert path in msg and key in msg and reason in msg


def test_unknown_profile_names_the_known_ones():
    with pytest.raises(ConfigError, match="realistic"):
        load_realism("nonesuch")


def test_each_profile_names_a_robot_tuning_that_loads():
    import math

    from omnisoccer.agent.agent import AgentParams
    from omnisoccer.agent.tuning import load_tuning

    base = AgentParams().localizer
    assert load_tuning(load_realism("ideal").robot_tuning).localizer_params(base) is base
    real = load_tuning(load_realism("realistic").robot_tuning).localizer_params(base)
    assert real.sigma_bearing == pytest.approx(math.radians(1.0))
    assert real.lines.cov_inflation == 8.0 and real.lines.point_sigma == base.lines.point_sigma
    harsh = load_tuning(load_realism("harsh").robot_tuning).localizer_params(base)
    assert harsh.sigma_bearing > real.sigma_bearing and harsh.lines.cov_inflation > 8.0


def test_a_bad_tuning_is_refused_with_key_and_reason(tmp_path):
    from omnisoccer.agent.tuning import load_tuning

    path = tmp_path / "t.toml"
    path.write_text('name = "t"\n[localizer]\nline_cov_inflation = 0.5\n')
    with pytest.raises(ConfigError, match=r"localizer\.line_cov_inflation = 0\.5: Input should be"):
        load_tuning(path)


def test_a_profile_may_name_a_tuning_file_that_sets_the_line_fits_iterations(tmp_path):
    """A team's own profile on the realistic world, with fewer RPROP iterations per tracking
    fit: every robot of the match fits with them, the rest of the tuning as before."""
    from omnisoccer.agent.tuning import load_tuning
    from omnisoccer.localization.frame_fix import F_ITERS
    from omnisoccer.match.runner import load_match

    tuning = tmp_path / "tuning-fast.toml"
    tuning.write_text('base = "realistic"\nname = "fast"\n[localizer]\nline_iterations = 10\n')
    profile = tmp_path / "realism-fast.toml"
    profile.write_text(f'base = "realistic"\nname = "fast"\nrobot_tuning = "{tuning}"\n')
    m = load_match("persia2003", seed=1, realism=str(profile))
    lines = [a.localizer.params.lines for a in m.agents]
    assert [ln.iterations for ln in lines] == [10] * len(m.agents)
    assert {ln.cov_inflation for ln in lines} == {8.0}  # the realistic tuning's, inherited
    assert m.agents[0].localizer._fixer.fc[F_ITERS] == 10.0  # what the compiled fix reads
    bad = tmp_path / "t.toml"
    bad.write_text('name = "t"\n[localizer]\nline_iterations = 0\n')
    with pytest.raises(ConfigError, match=r"localizer\.line_iterations = 0: Input should be"):
        load_tuning(bad)


def test_the_realistic_tuning_gives_each_sighting_the_published_noise():
    from omnisoccer.agent.agent import AgentParams
    from omnisoccer.agent.tuning import load_tuning

    base = AgentParams().sensor
    assert load_tuning("default").sensor_model(base) is base
    model = load_tuning("realistic").sensor_model(base)
    radial, tangential = model.ball_sigmas(4.0)
    assert radial == pytest.approx(0.01 * 16 - 0.04 + 0.039, rel=1e-6)  # 15.9 cm at 4 m
    assert tangential == pytest.approx(4.0 * math.radians(1.0), rel=1e-6)


@pytest.mark.parametrize(
    ("body", "key", "reason"),
    [
        ("[images]\nvignetting = 1.5\n", "images.vignetting", "less than"),
        ("[images]\nflicker_amplitude = -0.1\n", "images.flicker_amplitude", "greater"),
        ("[images]\nmotion_blur = 2\n", "images.motion_blur", "valid boolean"),
        ("[images]\nmirror_offset_sigma_m = 0.5\n", "images.mirror_offset_sigma_m", "less"),
        ("[images]\nwhite_balance_drift = 0.1\n", "images.white_balance_drift", "Extra inputs"),
    ],
)
def test_malformed_image_realism_is_refused_with_key_value_and_reason(tmp_path, body, key, reason):
    path, msg = refusal(tmp_path, body)
    assert path in msg and key in msg and reason in msg
    assert body.split("= ")[1].strip() in msg  # the value


def test_the_realistic_camera_blurs_flickers_drifts_and_vignettes():
    real, harsh = load_realism("realistic").images, load_realism("harsh").images
    assert real.motion_blur and harsh.motion_blur  # harsh inherits it
    assert 0 < real.flicker_amplitude < harsh.flicker_amplitude <= 1
    assert 0 < real.vignetting < harsh.vignetting < 1
    assert 0 < real.mirror_offset_sigma_m < harsh.mirror_offset_sigma_m <= 0.005
    assert load_realism("ideal").images.vignetting == 0.0

"""Reduced forms of every experiment, their figures asserted inside stated bands.

The full-size runs are `omnisoccer experiment NAME` (and `pytest -m slow`)."""

import json

import numpy as np
import pytest

from omnisoccer.experiments import (
    drill,
    heads,
    localization,
    odometry,
    rotation,
    team,
    worldmodel,
)
from omnisoccer.experiments import runner as runner_module
from omnisoccer.experiments.report import build_report
from omnisoccer.experiments.runner import play, run_jobs, write_result


@pytest.fixture(scope="module")
def matches():
    """One round of every pairing of the three robot types, one minute each."""
    return run_jobs(play, rotation.jobs(seeds=1, minutes=1.0), "matches", workers=1)


def test_rotation_three_heads_turn_less(matches, tmp_path):
    figures = rotation.summarise(matches)
    rpm = figures["rotations_per_minute"]
    assert set(rpm) == {"diff2", "omni3-onehead", "omni3"}
    # These three one-minute matches: 0.28-0.33 seen (diff2 7.6-8.0, one-head 2.7-4.0, omni3
    # 0.9-1.1 rpm); the band leaves room for changes elsewhere. Full size: <= 0.5 (paper 0.4).
    assert figures["ratio_three_head_to_one_head"] <= 0.45
    assert rpm["diff2"] > rpm["omni3-onehead"]
    rotation.plot(figures, tmp_path / "rotation.png")
    assert (tmp_path / "rotation.png").stat().st_size > 10_000


def test_team_summary_counts_every_pairing(matches):
    figures = team.summarise(matches)
    assert sum(p["n"] for p in figures["pairings"].values()) == len(matches) == 3
    for p in figures["pairings"].values():
        assert p["wins"] + p["draws"] + p["losses"] == p["n"]


def test_heads_scores_each_match_from_omni3s_side(matches, tmp_path):
    jobs = heads.jobs()
    assert len(jobs) == 20 and {j.minutes for j in jobs} == {10.0}
    assert [(j.home, j.seed) for j in jobs[:2]] == [("omni3", 0), ("omni3-onehead", 1)]
    types = {"omni3", "omni3-onehead"}
    pair = [r for r in matches if {r["job"]["home"], r["job"]["away"]} == types]
    figures = heads.summarise(pair)
    (row,) = figures["per_match"]
    home_goals, away_goals = row["score"]
    sign = 1 if row["home"] == "omni3" else -1
    assert row["goal_difference"] == sign * (home_goals - away_goals)
    assert figures["goal_difference_mean"] == row["goal_difference"]
    assert sum(figures["omni3_wins_draws_losses"]) == 1 and figures["goal_difference_ci95"] is None
    assert sum(figures["goals"].values()) == home_goals + away_goals
    rpm = figures["rotations_per_minute"]
    assert rpm["omni3"] < rpm["omni3-onehead"]  # the one-minute match: about 1 against 3-4
    heads.plot(figures, tmp_path / "heads.png")
    assert (tmp_path / "heads.png").stat().st_size > 10_000


def _drill_result(preset: str, kind: str, seed: int, scored: list[float | None]) -> dict:
    job = drill.DrillJob(preset, kind, seed, len(scored))
    trials = [{"scored_s": s, "rotations": 0.5 if preset == drill.ONE else 0.2} for s in scored]
    return {"job": vars(job), "trials": trials}


def test_drill_pairs_the_same_starts_and_counts_the_goals(tmp_path):
    results = [
        _drill_result(drill.ONE, "near", 0, [2.0, None, 3.0]),
        _drill_result(drill.THREE, "near", 0, [1.5, 1.0, None]),
        _drill_result(drill.THREE, "near", 1, [2.0]),
        _drill_result(drill.ONE, "near", 1, [2.5]),
    ]
    figures = drill.summarise(results)
    near = figures["starts"]["near"]
    assert "far" not in figures["starts"] and figures["trials_per_layout"] == {"near": 4}
    assert near[drill.THREE]["scored"] == 3 and near[drill.ONE]["scored_share"] == 0.75
    assert near[drill.THREE]["time_to_score_median_s"] == 1.5
    assert near[drill.ONE]["rotations_mean"] == 0.5
    # Starts 0 (1.5 against 2.0) and 3 (2.0 against 2.5), by seed: -0.5 s each.
    assert near["paired"] == {"starts": 2, "omni3_minus_onehead_s": -0.5, "ci95": [-0.5, -0.5]}
    drill.plot(figures, tmp_path / "drill.png")
    assert (tmp_path / "drill.png").stat().st_size > 10_000
    assert len(drill.jobs(seeds=2, trials=3)) == 2 * 2 * 2  # kinds x seeds x layouts


def test_worldmodel_fused_beats_single(matches):
    figures = worldmodel.summarise(matches)
    b = figures["ball_error_m"]
    # Better than the typical robot alone; about as good as the best one (the synthetic
    # detection model is near noise-free; on CAMBADA noise tests/worldmodel shows <= 0.8x).
    assert b["fused_median"] < np.median(b["single_robot_medians"])
    assert b["fused_median"] < 1.5 * b["best_single_median"]
    assert 0.002 < b["fused_median"] < 0.1  # m


def test_odometry_free_wheels_and_direct_method_win():
    r = odometry.drive(odometry.OdometryJob(seed=0, seconds=10.0))
    f = r["final"]
    assert r["slip_share"] > 0.05  # the course really slips
    assert f["drive_direct"]["position_error_m"] > 3 * f["free_direct"]["position_error_m"]
    assert f["free_direct"]["heading_error_deg"] < f["free_differential"]["heading_error_deg"]
    assert f["free_direct"]["drift_percent_of_distance"] < 0.5


def test_localization_course_figures():
    r = localization.course(localization.CourseJob("persia2003", seed=0, seconds=8.0))
    figures = localization.summarise([r])["persia2003"]
    assert figures["fused"]["rmse_m"] < 0.1
    assert figures["fused"]["rmse_m"] < figures["odometry_drive"]["rmse_m"]
    assert np.isfinite(figures["relocalization_s"]) and figures["relocalization_s"] < 4.0


def test_report_gathers_every_experiment(matches, tmp_path):
    write_result(tmp_path, "rotation", rotation.summarise(matches))
    write_result(tmp_path, "team", team.summarise(matches))
    rotation.plot(rotation.summarise(matches), tmp_path / "rotation.png")
    md, page = build_report(tmp_path)
    text = md.read_text()
    assert "Rotations per minute" in text and "Team strength" in text
    assert "![Rotations per minute (paper figure 5)](rotation.png)" in text
    assert '<img src="rotation.png"' in page.read_text()
    assert json.loads((tmp_path / "rotation.json").read_text())["matches"] == 3


_CALLS: list[int] = []


def _square(job: int) -> dict:
    _CALLS.append(job)
    return {"job": job, "value": job * job}


def test_run_jobs_plays_each_seeded_job_once_per_process():
    first = run_jobs(_square, [3, 4], "squares", workers=1)
    first[0]["value"] = -1  # a caller changing its copy does not change what is remembered
    again = run_jobs(_square, [4, 3, 5], "squares", workers=1)
    assert [r["value"] for r in again] == [16, 9, 25]
    assert _CALLS == [3, 4, 5]


_CUBES: list[int] = []


def _cube(job: int) -> dict:
    if job == 13:
        raise RuntimeError("stopped")  # the run is cut short here
    _CUBES.append(job)
    return {"job": job, "value": (job * job * job, job)}  # a tuple: JSON gives a list


def test_a_stopped_run_resumes_from_the_cache_and_other_code_runs_all(tmp_path, capsys):
    from omnisoccer.experiments.cache import ResultCache
    from omnisoccer.experiments.runner import use_cache

    try:
        use_cache(tmp_path)
        with pytest.raises(RuntimeError):
            run_jobs(_cube, [11, 12, 13], "cubes", workers=1)
        assert _CUBES == [11, 12]  # kept as each ended, before the stop
        runner_module._DONE.clear()  # a new process: only the disk remembers
        out = run_jobs(_cube, [11, 12, 14], "cubes", workers=1)
        assert _CUBES == [11, 12, 14]  # 11 and 12 read back, not run again
        assert [r["value"] for r in out] == [[1331, 11], [1728, 12], [2744, 14]]
        cache = ResultCache(tmp_path)
        (path,) = [p for p in cache.dir.iterdir() if p == cache.path(f"{__name__}._cube", 12)]
        path.write_text('{"job": 12, "res')  # cut short
        runner_module._DONE.clear()
        run_jobs(_cube, [12], "cubes", workers=1)
        assert _CUBES[-1] == 12  # unreadable: run again, not trusted
        assert f"{path}: " in capsys.readouterr().out  # and the file is named
        other = ResultCache(tmp_path, fingerprint="0" * 64)  # another version of the code
        assert other.get(f"{__name__}._cube", 11) is None
        assert cache.get(f"{__name__}._cube", 11) == {"job": 11, "value": [1331, 11]}
    finally:
        use_cache(None)
        runner_module._DONE.clear()


def test_the_code_fingerprint_changes_with_a_source_file(tmp_path, monkeypatch):
    import omnisoccer
    from omnisoccer.experiments import cache as cache_module

    pkg = tmp_path / "omnisoccer"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("X = 1\n")
    monkeypatch.setattr(omnisoccer, "__file__", str(pkg / "__init__.py"))
    cache_module.code_fingerprint.cache_clear()
    try:
        one = cache_module.code_fingerprint()
        (pkg / "__pycache__").mkdir()
        (pkg / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"\0")  # compiled: ignored
        (pkg / "README.md").write_text("notes")  # documentation: ignored
        cache_module.code_fingerprint.cache_clear()
        assert cache_module.code_fingerprint() == one
        (pkg / "preset.toml").write_text("mass = 1")  # data: counted
        cache_module.code_fingerprint.cache_clear()
        assert cache_module.code_fingerprint() != one
        one = cache_module.code_fingerprint()
        (pkg / "a.py").write_text("X = 2\n")
        cache_module.code_fingerprint.cache_clear()
        assert cache_module.code_fingerprint() != one
    finally:
        cache_module.code_fingerprint.cache_clear()


def test_power_calculation_for_the_goal_difference():
    from omnisoccer.experiments.heads import matches_for_power

    # one sd of effect: (1.96 + 0.84)^2 = 7.85 -> 8 matches; a tenth of it: 100 times as many
    assert matches_for_power(1.0, 1.0) == 8
    assert 780 <= matches_for_power(0.1, 1.0) <= 790
    # the committed heads run: +0.35 goals, sd 2.83 between matches: about 515 matches
    assert 500 < matches_for_power(0.35, 2.83) < 530
    assert matches_for_power(0.0, 1.0) is None


def test_realism_reaches_the_physics_experiments():
    """Under ``realistic`` the robot's wheels are off their nominal radii, which the free-wheel
    odometry cannot know: its drift grows; the drill still plays (its bodies as built)."""
    from omnisoccer.experiments import drill, odometry

    ideal = odometry.drive(odometry.OdometryJob(0, 20.0))
    real = odometry.drive(odometry.OdometryJob(0, 20.0, realism="realistic"))
    drift = [r["final"]["free_direct"]["drift_percent_of_distance"] for r in (ideal, real)]
    assert drift[1] > 1.5 * drift[0]
    out = drill.shooting_trials(drill.DrillJob(drill.THREE, "near", 0, 2, realism="realistic"))
    assert len(out["trials"]) == 2 and out["job"]["realism"] == "realistic"


def test_the_experiment_command_refuses_an_unknown_profile(tmp_path):
    from typer.testing import CliRunner

    from omnisoccer.cli import app

    r = CliRunner().invoke(app, ["experiment", "drill", "--out", str(tmp_path), "--realism", "x"])
    assert r.exit_code != 0 and "no realism preset named 'x'" in r.output


def test_the_report_puts_each_realism_profile_in_a_column(tmp_path):
    write_result(tmp_path, "drill", {"scored": 0.9, "only_ideal": 1})  # ideal by default
    write_result(tmp_path, "drill-realistic", {"scored": 0.7}, realism="realistic")
    write_result(tmp_path, "team", {"n": 3}, realism="harsh")
    (tmp_path / "drill-realistic.png").write_bytes(b"png")
    text = build_report(tmp_path)[0].read_text()
    assert "| figure | value (ideal) | value (realistic) |" in text
    assert "| scored | 0.9 | 0.7 |" in text and "| only_ideal | 1 |  |" in text
    assert "![Loose ball, empty goal: three kickers against one, realistic]" in text
    assert "| realism |" not in text  # the profile heads the column, it is no figure
    assert "Realism profile: harsh." in text  # a single profile is named in the text


def test_the_half_experiment_runs_from_the_command_line(tmp_path):
    """`omnisoccer experiment half --quick`: three seeds per start on msl2024, realistic."""
    from typer.testing import CliRunner

    from omnisoccer.cli import app

    args = ["experiment", "half", "--quick", "--workers", "1", "--no-cache", "--out", str(tmp_path)]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    figures = json.loads((tmp_path / "half.json").read_text())
    mirrored, correct = figures["starts"]["mirrored"], figures["starts"]["correct"]
    assert mirrored["runs"] == 3 and mirrored["resolved"] == 3
    assert mirrored["resolved_s_max"] <= 3.0 and mirrored["wrong_half_at_end"] == 0
    assert correct["resolved"] == 3 and correct["flips"] == 0  # a right estimate never mirrored
    assert figures["starts"]["unknown"]["wrong_half_at_end"] == 0
    assert (tmp_path / "half.png").stat().st_size > 10_000


def test_the_skill_experiment_plays_each_seed_with_and_without_the_skill(tmp_path):
    """Reduced form: one seed, half a minute each. The plain arm is the ordinary seeded
    match; the skilled arm's skill never fails a plan."""
    from omnisoccer.experiments import skill
    from omnisoccer.experiments.runner import MatchJob

    jobs = skill.jobs(seeds=1, minutes=0.5)
    assert [(j.seed, j.skilled) for j in jobs] == [(300, True), (300, False)]
    results = run_jobs(skill.play_skill, jobs, "skill", workers=1)
    plain = play(MatchJob("persia2003", "omni3", "omni3", 300, 0.5, "realistic"))
    assert results[1]["score"] == plain["score"] and results[1]["skill"]["handovers"] == 0
    figures = skill.summarise(results)
    arm = figures["arms"]["skilled"]
    assert arm["matches"] == 1 and arm["policy_errors"] == 0
    assert 0.0 <= arm["skill_seconds_per_minute"] <= 4 * 60.0  # four robots at most
    assert figures["arms"]["plain"]["skill_seconds_per_minute"] == 0.0
    row = figures["per_match"][1]
    assert row["goal_difference"] == row["goals_for"] - row["goals_against"]
    skill.plot(figures, tmp_path / "skill.png")
    assert (tmp_path / "skill.png").stat().st_size > 10_000

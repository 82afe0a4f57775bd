"""A field with two goals of one colour (msl2024): white-goal triangulation, parallel lines,
relocalization with the mirror tie, and the ambiguity flag."""

from __future__ import annotations

import numpy as np

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.hal.detections import Detections, GoalDetection
from omnisoccer.hal.frames import SensorFrame
from omnisoccer.localization import Localizer
from omnisoccer.localization.localizer import observable_part
from omnisoccer.localization.relocalization import mirror_pose
from omnisoccer.localization.triangulation import (
    goal_hypotheses,
    goal_posts_seen,
    triangulate_goals,
)

MSL = FieldGeometry(load_field("msl2024"))
ROBOT = load_robot("omni3")
STILL = dict(
    drive_ticks=np.zeros(3, np.int64),
    free_ticks=np.zeros(3, np.int64),
    kicker_ready=np.ones(3, bool),
    ball_in_mouth=-1,
)


def _white_goals(pose, swap=False):
    """The two white goals as a robot at ``pose`` sees them (hand-made detections)."""
    posts = goal_posts_seen(MSL)
    d = posts - np.asarray(pose[:2])
    b = wrap_pi(np.arctan2(d[:, 1], d[:, 0]) - pose[2])
    goals = [
        GoalDetection("white", left_bearing=float(b[1]), right_bearing=float(b[0])),
        GoalDetection("white", left_bearing=float(b[3]), right_bearing=float(b[2])),
    ]
    return goals[::-1] if swap else goals


def test_white_goals_are_not_triangulated_as_coloured_but_give_both_hypotheses():
    pose = np.array([3.0, -2.0, 0.7])
    goals = _white_goals(pose)
    assert triangulate_goals(goals, MSL, pose) is None  # no colour tells the goals apart
    for swap in (False, True):  # the detections' order does not matter
        hyps = goal_hypotheses(
            _white_goals(pose, swap), MSL, prior=pose + np.array([0.2, 0.1, 0.05])
        )
        assert len(hyps) == 2 and all(h.ambiguous for h in hyps)
        # Tracking: the first is the goals' assignment consistent with the estimate ...
        assert np.hypot(*(hyps[0].pose[:2] - pose[:2])) < 1e-4
        assert abs(wrap_pi(hyps[0].pose[2] - pose[2])) < 1e-4
        # ... and the other is its 180-degree mirror (relocalization keeps both).
        assert np.allclose(hyps[1].pose, mirror_pose(pose), atol=1e-4)
    # The mirror prior picks the mirror first.
    first = goal_hypotheses(goals, MSL, prior=mirror_pose(pose))[0]
    assert np.allclose(first.pose, mirror_pose(pose), atol=1e-4)


def test_one_white_goal_or_another_colour_gives_nothing():
    pose = np.array([-4.0, 1.0, 2.0])
    goals = _white_goals(pose)
    assert goal_hypotheses(goals[:1], MSL, pose) == []
    yellow = [GoalDetection("yellow", g.left_bearing, g.right_bearing) for g in goals]
    assert goal_hypotheses(yellow, MSL, pose) == []
    # Two detections of the same goal (centres close together) are not a pair.
    assert goal_hypotheses([goals[0], goals[0]], MSL, pose) == []


def _fed(loc, t, det):
    loc.on_sensor_frame(SensorFrame(t=t, robot=0, **STILL), now=t)
    return loc.on_detections(det, now=t)


def test_tracking_uses_the_white_goal_consistent_with_the_estimate():
    pose = np.array([6.0, 2.5, -0.4])
    loc = Localizer(MSL, ROBOT, np.random.default_rng(0), pose=pose + np.array([0.05, -0.04, 0.01]))
    for k in range(30):
        t = 0.02 * (k + 1)
        rep = _fed(loc, t, Detections(t=t, goals=tuple(_white_goals(pose, swap=k % 2 == 1))))
        assert rep.results["goals"].accepted
    est = loc.estimate()
    assert np.hypot(*(est.pose[:2] - pose[:2])) < 0.02 and not est.ambiguous


def test_lost_robot_on_a_symmetric_field_relocalizes_ambiguous_in_its_own_half():
    """No history (no heading): the white goals give a pose and its mirror; the localizer
    takes the one in its own half (the rule positions) and flags the ambiguity."""
    truth = np.array([-5.0, 3.0, 1.0])  # in the own half of a team attacking +x
    for own in (-1, +1):
        loc = Localizer(MSL, ROBOT, np.random.default_rng(1), pose=None)
        loc.own_half_sign = own
        for k in range(6):
            t = 0.03 * (k + 1)
            _fed(loc, t, Detections(t=t, goals=tuple(_white_goals(truth))))
        est = loc.estimate()
        assert not est.lost and est.ambiguous and est.confidence <= 0.05
        want = truth if own == -1 else mirror_pose(truth)
        assert np.hypot(*(est.pose[:2] - want[:2])) < 0.05
        loc.resolve_mirror(flip=own == +1)  # the team's cues say where it is
        est = loc.estimate()
        assert not est.ambiguous and np.hypot(*(est.pose[:2] - truth[:2])) < 0.05
        assert loc.mirror_flips == int(own == +1)


def test_parallel_lines_keep_the_prior_along_them():
    """A fix that only constrains x (lines parallel to y) moves nothing along y, and keeps its
    x and heading."""
    x_ref = np.array([1.0, 2.0, 0.3])
    z = np.array([1.2, 3.5, 0.32])
    r = np.diag([0.05**2, 2.0**2, 0.03**2])
    out = observable_part(z, r, x_ref, 1.9)
    assert np.allclose(out, [1.2, 2.0, 0.32])
    # Rotated: the unconstrained direction is along (1, 1).
    c = np.array([[1.0, 1.0], [-1.0, 1.0]]) / np.sqrt(2)
    r2 = np.eye(3) * 0.03**2
    r2[:2, :2] = c.T @ np.diag([4.0, 0.05**2]) @ c
    out = observable_part(x_ref + np.array([1.1, 0.9, 0.0]), r2, x_ref, 1.9)
    assert np.allclose(
        out, x_ref + np.array([0.1, -0.1, 0.0])
    )  # only the part across (1, 1) is kept
    assert np.allclose(observable_part(z, np.eye(3) * 0.01, x_ref, 1.9), z)  # well fixed


def test_the_eigenvalue_bound_changes_no_fix():
    """The bound that skips LAPACK's eigenvalues gives what the eigenvalues give, to the bit,
    for covariances well inside, near and beyond the limit."""
    rng = np.random.default_rng(4)
    x_ref = np.array([1.0, 2.0, 0.3])
    lim = 1.9**2

    def by_eigh(z, r):
        vals, vecs = np.linalg.eigh(r[:2, :2])
        if vals[-1] <= lim:
            return z
        d = z[:2] - x_ref[:2]
        for k in range(2):
            if vals[k] > lim:
                d = d - vecs[:, k] * float(vecs[:, k] @ d)
        return np.concatenate([x_ref[:2] + d, z[2:]])

    for _ in range(2000):
        a = rng.uniform(0.0, np.pi)
        c, s = np.cos(a), np.sin(a)
        rot = np.array([[c, -s], [s, c]])
        vals = lim * rng.uniform(0.0, 1.2, 2) ** rng.choice([1.0, 4.0])
        r = np.eye(3) * 0.01
        r[:2, :2] = rot @ np.diag(vals) @ rot.T
        z = x_ref + rng.normal(0.0, 0.5, 3)
        np.testing.assert_array_equal(observable_part(z, r, x_ref, 1.9), by_eigh(z, r))


def test_lost_without_heading_on_msl2024_relocalizes_from_lines_to_the_pose_or_its_mirror():
    """Lines alone on a symmetric field: a pose and its mirror tie for ever, so the pair is
    one hypothesis (before, the tie kept the robot lost: the runner-up never fell behind)."""
    from omnisoccer.sim.camera.synthetic import SyntheticDetector

    truth = np.array([-1.5, 0.8, 0.4])  # beside the centre circle: lines of every direction
    det = SyntheticDetector(MSL, np.random.default_rng(3))
    loc = Localizer(MSL, ROBOT, np.random.default_rng(4), pose=None)
    for k in range(12):
        t = 0.033 * (k + 1)
        d = det.detect(truth, t)
        _fed(loc, t, Detections(t=t, line_points_rcs=d.line_points_rcs))
    est = loc.estimate()
    assert not est.lost and est.ambiguous
    err = min(np.hypot(*(est.pose[:2] - p[:2])) for p in (truth, mirror_pose(truth)))
    assert err < 0.15


def test_parallel_lines_with_a_slipped_odometry_inflate_instead_of_losing_the_robot():
    """Only the touch line in view (a fit free along x) and the odometry 25 cm off across it
    and 30 cm along it: the rejected fixes agree across the line, so the filter widens and
    takes them rather than declaring the robot lost; along the line the estimate keeps the
    odometry's x (no drift, no jump)."""
    truth = np.array([-3.0, -5.0, 0.0])
    xs = np.linspace(-5.0, -1.0, 40)
    touch = np.column_stack([xs, np.full_like(xs, -MSL.half_width)])  # 2 m to the right
    pts = touch - truth[:2]
    loc = Localizer(MSL, ROBOT, np.random.default_rng(5), pose=truth + np.array([0.3, 0.25, 0.0]))
    rng = np.random.default_rng(6)
    for k in range(20):
        t = 0.033 * (k + 1)
        noisy = pts + rng.normal(0.0, 0.02, pts.shape)
        _fed(loc, t, Detections(t=t, line_points_rcs=noisy))
    est = loc.estimate()
    assert not est.lost and loc.relocalizations == 0
    assert abs(est.pose[1] - truth[1]) < 0.08  # across the line: corrected
    assert abs(est.pose[0] - (truth[0] + 0.3)) < 0.05  # along it: the odometry's

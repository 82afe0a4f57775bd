"""The robot's self-localization: odometry, vision fixes, fusion and relocalization in one
component, fed through two calls, one per sensor.

    on_sensor_frame(frame)   # 200 Hz: odometry increment -> filter predict
    on_detections(det)       # 30 Hz: goal triangulation and/or line matching -> filter update
    estimate()               # pose, covariance, confidence

Per camera frame (captured at ``det.t``, older than the newest odometry):

1. the filter's state at ``det.t`` is the prior; with the mirror self-calibration on
   (:mod:`.mirror_calibration`) the line points are corrected by the mirror's learnt tilt;
2. *goal triangulation* if both goals are seen (coloured: global; two of one colour, white MSL
   goals: both assignments are tried and the one consistent with the prior is taken);
3. *line matching* started at the prior (Lauer et al.: the predicted pose is the start); along
   a direction the fix leaves unconstrained (only parallel lines seen) it keeps the prior
   (:func:`observable_part`), so the filter leans on odometry there; with the calibration on,
   the frame's own tilt (the camera pitching) is estimated from the fit's residuals and the
   points fitted again without it, and a frame the filter accepts while confident teaches the
   mirror's fixed tilt;
4. each fix goes through the filter's gate and latency replay (:class:`PoseEkf`);
5. from the ``inflate_after``-th frame in a row with fixes but none passing, if the rejected
   fixes agree with each other (wheel slip shifts them alike, outliers scatter), the covariance
   is inflated (x4 per frame: slip can make odometry worse than its covariance says);
6. if ``lost_after`` frames in a row bring fixes but none passes, the robot is *lost*
   (kidnapped, or the filter diverged): from then on every frame generates global hypotheses
   (triangulation, or :func:`global_hypotheses` with the odometry heading as hint), each
   hypothesis is carried forward by odometry and re-found in later frames, and the first one
   found in ``confirm_frames`` frames in a row re-initialises the filter. On a symmetric field
   (two goals of one colour) a pose and its mirror are one hypothesis: the odometry heading
   picks the member if it is trusted, otherwise the estimate is *ambiguous* (the member in the
   robot's own half, ``own_half_sign``, low confidence) until :meth:`Localizer.resolve_mirror`
   settles it (the agent, from the team's cues).

The *vision* pose (for scoring vision alone) is the triangulation refined by line matching
on fields with coloured goals, and the line-matching fix otherwise.

While tracking, steps 1-4 of a frame with enough line points (and the calibration's lesson)
are one compiled call (:mod:`.frame_fix`), the same floats as the steps one by one.
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import RobotConfig
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import SensorFrame, SensorFrames
from omnisoccer.localization.frame_fix import FrameFixer
from omnisoccer.localization.line_matching import (
    LineMatch,
    LineMatchParams,
    distance_map_for,
    match_checked,
)
from omnisoccer.localization.line_noise import line_point_weights
from omnisoccer.localization.mirror_calibration import (
    MirrorCalibration,
    MirrorCalibrationParams,
)
from omnisoccer.localization.odometry import (
    EncoderWheels,
    Method,
    Odometry,
    OdometryState,
    WheelSet,
    _direct_rows,
)
from omnisoccer.localization.pose_filter import EkfParams, PoseEkf, UpdateResult, compose
from omnisoccer.localization.relocalization import (
    RelocalizationParams,
    global_hypotheses,
    mirror_pose,
)
from omnisoccer.localization.triangulation import TriangulationFix, goal_hypotheses
from omnisoccer.localization.validation import (
    LocalizationInputError,
    all_finite,
    check_points,
    check_time,
)


@dataclass(frozen=True)
class LocalizerParams:
    """Settings of the whole component.

    Attributes:
        wheels: encoder set for odometry (``"free"`` or ``"drive"``).
        method: odometry method (``"direct"`` or ``"differential"``).
        period_s: odometry loop period (s).
        use_goals: triangulate when both coloured goals are seen.
        use_lines: match field lines.
        refine_vision_pose: with coloured goals, refine the triangulation by line matching for
            ``VisionReport.vision_pose`` (scoring only; the filter never uses it: off saves one
            line match per frame).
        sigma_bearing: goal-post bearing noise (rad).
        max_triangulation_residual_rad: triangulations fitting the bearings worse are dropped.
        min_line_points: fewer points are not matched.
        min_inliers: line fits with a smaller inlier share are failures.
        inflate_after: frames in a row with fixes but none accepted before the covariance is
            inflated by ``inflate_factor`` (per further such frame).
        inflate_factor: see ``inflate_after``.
        inflate_spread_m: ... provided the rejected fixes' innovations agree within this (m)
            and 0.1 rad (slip shifts them alike; outliers scatter).
        lost_after: frames in a row with fixes but no accepted fix before the robot is lost.
        confirm_frames: frames in a row a hypothesis must be re-found to be accepted.
        hint_frames: lost frames during which the odometry heading restricts the search.
        reloc_max_std_m: a line hypothesis counts only if its position is this well fixed (m).
        reloc_error_margin: ... and the runner-up's mean kernel error is this much higher.
        unobservable_std_m: a line fix's position direction with a larger standard deviation
            (m) is one the lines do not constrain at all (only parallel lines seen; just below
            the matcher's ``max_std``, so only its floored directions): the fix keeps the prior
            there (:func:`observable_part`). A direction the lines constrain loosely (a line's
            end in view) still corrects: a shoved robot's odometry is wrong along it too.
        ambiguous_confidence: the confidence reported at most while the half is unknown.
        future_tolerance_s: input stamped up to this after ``now`` is still accepted (s).
        max_gap_s: a sensor frame this much after the previous one needs a second to confirm.
        init_std: (m, m, rad) standard deviations after a (re)initialisation.
        ekf, lines, reloc: the parts' settings.
        calibration: the mirror-tilt self-calibration (:mod:`.mirror_calibration`; off by
            default): line points are corrected by its estimate before any matching.
    """

    wheels: WheelSet = "free"
    method: Method = "direct"
    period_s: float = 0.005
    use_goals: bool = True
    use_lines: bool = True
    refine_vision_pose: bool = True
    sigma_bearing: float = 0.0087
    max_triangulation_residual_rad: float = 0.05
    min_line_points: int = 10
    min_inliers: float = 0.55
    inflate_after: int = 3
    inflate_factor: float = 4.0
    inflate_spread_m: float = 0.15
    lost_after: int = 8
    confirm_frames: int = 3
    hint_frames: int = 150
    reloc_max_std_m: float = 0.15
    reloc_error_margin: float = 0.05
    unobservable_std_m: float = 1.9
    ambiguous_confidence: float = 0.05
    future_tolerance_s: float = 0.01
    max_gap_s: float = 0.5
    init_std: tuple[float, float, float] = (0.1, 0.1, 0.05)
    ekf: EkfParams = field(default_factory=EkfParams)
    lines: LineMatchParams = field(
        default_factory=lambda: LineMatchParams(iterations=20, iterations_few=30)
    )
    reloc: RelocalizationParams = field(default_factory=RelocalizationParams)
    calibration: MirrorCalibrationParams = field(default_factory=MirrorCalibrationParams)


def observable_part(
    z: NDArray[np.float64], r: NDArray[np.float64], x_ref: NDArray[np.float64], max_std: float
) -> NDArray[np.float64]:
    """The fix ``z`` (3,) with its position moved onto the prior ``x_ref`` (3,) along every
    direction its covariance ``r`` (3, 3) leaves unconstrained (standard deviation above
    ``max_std``, m).

    Seeing only parallel lines, a line fit slides freely along them: its position there is
    wherever RPROP stopped, which is noise. With ``r``'s large variance there the filter's gain
    along the lines is small but not zero, so such fixes would still make the estimate drift
    (and the rejected ones scatter, hiding a real slip from the consistency check). Along
    those directions the fix says what the prior says; along the lines' normal and in heading
    it is untouched, and ``r`` is kept, so the filter leans on odometry along the lines.
    """
    lim = max_std * max_std
    # Both eigenvalues are at most the larger absolute row sum (Gershgorin; of the lower
    # triangle, which eigh reads): well below the limit, eigh's answer is known.
    r00, r10, r11 = abs(float(r[0, 0])), abs(float(r[1, 0])), abs(float(r[1, 1]))
    if max(r00 + r10, r10 + r11) < 0.999 * lim:
        return z
    vals, vecs = np.linalg.eigh(r[:2, :2])
    if vals[-1] <= lim:
        return z
    out = np.array(z, dtype=float)
    d = out[:2] - x_ref[:2]
    for k in range(2):
        if vals[k] > lim:
            v = vecs[:, k]
            d = d - v * float(v @ d)
    out[:2] = x_ref[:2] + d
    return out


class LocalizationEstimate(NamedTuple):
    """The output the world model uses. A named tuple: one is made at every change of the
    filter (several a control tick in a match).

    Attributes:
        t: time of the estimate (s).
        pose: (3,) ``[x, y, theta]`` (m, rad, FCS).
        cov: (3, 3) covariance.
        confidence: in [0, 1]; 0 while lost.
        lost: the component is relocalizing.
        ambiguous: on a symmetric field, the pose and its 180-degree mirror both stand
            (relocalized without a trusted heading); confidence is then at most
            ``LocalizerParams.ambiguous_confidence``: do not drive off on it.
    """

    t: float
    pose: NDArray[np.float64]
    cov: NDArray[np.float64]
    confidence: float
    lost: bool
    ambiguous: bool = False


class VisionReport(NamedTuple):
    """What one camera frame did: the ``vision_pose`` (3,) (m, rad, FCS) or None, the filter's
    results per fix (``"goals"``, ``"lines"``), ``rejected`` with a reason for a malformed
    frame, and whether it ``relocalized`` the robot. A named tuple: one is made every frame."""

    vision_pose: NDArray[np.float64] | None
    results: dict[str, UpdateResult]
    rejected: str = ""
    relocalized: bool = False


@dataclass
class _Candidate:
    pose: NDArray[np.float64]
    t: float
    streak: int


class Localizer:
    """Self-localization of one robot (see module docs).

    Args:
        geometry: the field.
        robot: the robot preset (encoder wheels).
        rng: generator for the random restarts of relocalization.
        pose: starting pose (3,), or None to start lost (global localization).
        t0: starting time (s).
        params: settings.
        heading_hint: heading (rad) to resolve the field symmetry when starting lost.
    """

    def __init__(
        self,
        geometry: FieldGeometry,
        robot: RobotConfig,
        rng: np.random.Generator,
        pose: ArrayLike | None = None,
        t0: float = 0.0,
        params: LocalizerParams = LocalizerParams(),
        heading_hint: float | None = None,
    ) -> None:
        self.field = geometry
        self.params = params
        self.rng = rng
        self.dmap = distance_map_for(geometry.config)
        self.calibration = MirrorCalibration(params.calibration)
        start = np.zeros(3) if pose is None else np.asarray(pose, dtype=float)
        if heading_hint is not None:
            start[2] = heading_hint
        wheels = EncoderWheels.from_robot(robot, params.wheels)
        self.odometry = Odometry(wheels, params.method, start, params.period_s)
        p0 = np.diag(np.square(params.init_std)) if pose is not None else np.diag([25.0, 25.0, 4.0])
        self.ekf = PoseEkf(start, p0, t0, params.ekf)
        self._fixer = FrameFixer(
            self.dmap,
            params.lines,
            self.calibration,
            params.min_inliers,
            params.unobservable_std_m,
            params.ekf.gate_chi2,
            params.ekf.confidence_ref_m,
        )
        self.lost = pose is None
        # A field with two goals of one colour looks the same from a pose and its mirror.
        self.symmetric = geometry.goal_colour(0) == geometry.goal_colour(1)
        self.ambiguous = False  # relocalized on a symmetric field, the half not yet known
        self.own_half_sign = 0  # sign of x in the robot's own half (0: unknown); see module
        self.mirror_flips = 0
        self._heading_trusted = pose is not None or heading_hint is not None
        self._misses = 0
        self._lost_frames = 0
        self._rejected_innovations: deque[NDArray[np.float64]] = deque(maxlen=8)
        self._rejected_covs: deque[NDArray[np.float64]] = deque(maxlen=8)
        self._candidates: list[_Candidate] = []
        self._started = False
        self._held_frame: SensorFrame | None = None
        self.rejected_sensor_frames = 0
        self.rejected_detections = 0
        self.last_rejection = ""
        self.relocalizations = 0
        self._estimate: LocalizationEstimate | None = None  # see estimate()
        self._estimate_revision = -1
        # The stacked odometry rows of the localizers this one leads in _step_direct (None:
        # none kept): the states made there and the rows they are views of.
        self._odometry_rows: _OdometryRows | None = None

    # ------------------------------------------------------------ odometry
    def on_sensor_frame(self, frame: SensorFrame, now: float | None = None) -> bool:
        """Predict with one encoder frame; False (and nothing changes) if it is malformed.

        A frame stamped more than ``max_gap_s`` after the previous one is held back until the
        next frame confirms the new time (a real pause): a single frame from the future is then
        dropped instead of poisoning the time base. With ``now`` such frames are caught at once.

        Args:
            frame: the frame.
            now: the agent's clock (s); a frame stamped after it (plus tolerance) is rejected.
        """
        p = self.params
        try:
            where = f"sensor frame of robot {frame.robot}"
            if now is not None:
                check_time(frame.t, where, now=now, future_tolerance_s=p.future_tolerance_s)
            held, self._held_frame = self._held_frame, None
            gap = float(frame.t) - self.ekf.t if self._started else 0.0
            if gap > p.max_gap_s:
                if held is None or not 0.0 < float(frame.t) - held.t <= p.max_gap_s:
                    self._held_frame = frame
                    raise LocalizationInputError(
                        f"{where}: stamped {gap:.3f} s after the previous frame; held until the "
                        "next frame confirms the new time"
                    )
                self._fuse_frame(held)  # two frames agree: the stream really paused
            self._fuse_frame(frame)
        except LocalizationInputError as err:
            self.rejected_sensor_frames += 1
            self.last_rejection = str(err)
            return False
        return True

    @staticmethod
    def on_sensor_frames(
        localizers: Sequence[Localizer],
        frames: SensorFrames,
        robots: Sequence[int],
        now: float | None = None,
    ) -> list[bool]:
        """:meth:`on_sensor_frame` of every ``localizers[k]`` with ``frames.frame(robots[k])``
        (one instant of several robots): the same results, the direct method's arithmetic of
        all of them in one compiled call per encoder set (:func:`~.odometry._direct_rows`).

        A localizer whose frame needs more than a plain step (its first frame, a held frame or
        a gap, another method, a frame its checks reject) takes its own
        :meth:`on_sensor_frame`, which also counts a rejection.

        Returns:
            (k,) whether each localizer took its frame.
        """
        t = float(frames.t)
        took = [True] * len(localizers)
        sets: dict[tuple[str, int], list[int]] = {}
        for k, (loc, r) in enumerate(zip(localizers, robots, strict=True)):
            if type(loc) is Localizer and loc._plain_step(t, now):
                w = loc.odometry.wheels
                counts = frames.n_free[r] if w.source == "free" else frames.n_drive[r]
                if counts == w.n:
                    sets.setdefault((w.source, w.n), []).append(k)
                    continue
            took[k] = loc.on_sensor_frame(frames.frame(r), now=now)
        for (source, n), ks in sets.items():
            ticks = frames.free_ticks if source == "free" else frames.drive_ticks
            rows = [robots[k] for k in ks]
            locs = [localizers[k] for k in ks]
            counts = ticks[rows, :n]
            if counts.dtype.kind not in "iu":  # floats may be malformed: one by one
                for k in ks:
                    took[k] = localizers[k].on_sensor_frame(frames.frame(robots[k]), now=now)
                continue
            took_set = _step_direct(locs, t, counts)
            for k, ok in zip(ks, took_set, strict=True):
                if ok is None:  # the frame failed a check: the robot's own path counts it
                    took[k] = localizers[k].on_sensor_frame(frames.frame(robots[k]), now=now)
                else:
                    took[k] = ok
        return took

    def _plain_step(self, t: float, now: float | None) -> bool:
        """Whether a frame at ``t`` (s) is a plain odometry step for this localizer: started,
        nothing held, the direct method, finite and after the last frame, within the gap, not
        in the future of ``now``."""
        state, p = self.odometry.state, self.params
        return (
            self._started
            and self._held_frame is None
            and self.odometry.method == "direct"
            and math.isfinite(t)
            and t > state.t
            and 0.0 < t - self.ekf.t <= p.max_gap_s
            and (now is None or t <= now + p.future_tolerance_s)
        )

    def _fuse_frame(self, frame: SensorFrame) -> None:
        step = self.odometry.update(frame)
        if not self._started:
            self.ekf.reset(self.ekf.x, self.ekf.P, frame.t)
            self._started = True
        else:
            self.ekf.predict(frame.t, step.delta_rcs, step.cov, dt=step.dt)

    # ------------------------------------------------------------ vision
    def on_detections(self, det: Detections, now: float | None = None) -> VisionReport:
        """Correct with one camera frame's detections (see module docs)."""
        try:
            check_time(
                det.t, "detections", now=now, future_tolerance_s=self.params.future_tolerance_s
            )
            pts = det.line_points_rcs
            if not (  # check_points' checks, its message made only on failure
                type(pts) is np.ndarray
                and pts.dtype == np.float64
                and pts.ndim == 2
                and pts.shape[1] == 2
                and all_finite(pts)
            ):
                pts = check_points(pts, f"detections at t={det.t}", "line points")
            if not self._started or det.t > self.ekf.t + self.params.ekf.future_tolerance_s:
                raise LocalizationInputError(
                    f"detections at t={det.t}: newer than the odometry (t={self.ekf.t})"
                )
        except LocalizationInputError as err:
            self.rejected_detections += 1
            self.last_rejection = str(err)
            return VisionReport(None, {}, rejected=str(err))
        p = self.params
        t = float(det.t)
        if (
            not self.lost
            and p.use_lines
            and len(pts) >= max(p.min_line_points, 3)  # a fit needs 3
            and not (p.refine_vision_pose and p.use_goals and det.goals)
        ):
            k = self.ekf.fix_row(t)
            if k is not None:  # the common path: one compiled call (see frame_fix)
                return self._track(det, pts, t, k)
        x_ref, _ = self.ekf.state_at(t)
        pts = self.calibration.correct(pts)  # the mirror's fixed tilt (if calibrating)
        tris: list[TriangulationFix] = []
        if p.use_goals and det.goals:
            tris = goal_hypotheses(det.goals, self.field, x_ref, p.sigma_bearing)
            tris = [f for f in tris if f.residual_rad <= p.max_triangulation_residual_rad]
        # Tracking takes the goals' assignment consistent with the estimate (white goals).
        tri = tris[0] if tris else None
        use_pts = p.use_lines and len(pts) >= max(p.min_line_points, 3)  # a fit needs 3
        weights = line_point_weights(pts) if use_pts else None
        if self.lost:
            return self._relocalize(det.t, tris, pts if use_pts else None, weights, x_ref)
        fixes: dict[str, tuple[NDArray, NDArray]] = {}
        vision_pose = None
        if tri is not None:
            fixes["goals"] = (tri.pose, tri.cov)
            vision_pose = tri.pose
            if use_pts and p.refine_vision_pose:
                refined = match_checked(pts, weights, tri.pose, self.dmap, p.lines)
                if refined.inlier_fraction >= p.min_inliers:
                    vision_pose = refined.pose
        lm = None
        frame_info = None
        if use_pts:
            if p.calibration.enabled:  # the fit, and again without the frame's own tilt
                lm, frame_info = self.calibration.line_fix(
                    pts, weights, x_ref, self.dmap, p.lines, p.min_inliers
                )
            else:
                lm = match_checked(pts, weights, x_ref, self.dmap, p.lines)
            if lm.inlier_fraction >= p.min_inliers:
                fixes["lines"] = (
                    observable_part(lm.pose, lm.cov, x_ref, p.unobservable_std_m),
                    lm.cov,
                )
                if tri is None:
                    vision_pose = lm.pose
        results: dict[str, UpdateResult] = {}
        if fixes:
            results = dict(zip(fixes, self.ekf.update_all(list(fixes.values()), t), strict=True))
        tried = bool(fixes) or (lm is not None)
        accepted = any(r.accepted for r in results.values())
        return self._decide(x_ref, fixes, results, accepted, tried, frame_info, vision_pose)

    def _track(self, det: Detections, pts: NDArray, t: float, k: int) -> VisionReport:
        """:meth:`on_detections` while tracking with enough line points, the filter's history
        reaching back to the capture time ``t`` (row ``k``): the same steps, the line fix and
        the filter's update in one compiled call (:mod:`.frame_fix`). A frame whose fixes the
        kernel settled and the filter accepted ends here (what :meth:`_decide` does with it:
        the misses cleared); the others go on to :meth:`_decide`."""
        p = self.params
        ekf = self.ekf
        tri = None
        if p.use_goals and det.goals:
            # The state at t, as state_at gives it (read before the fix replays the history).
            # Tracking takes the first hypothesis within the residual bound.
            max_res = p.max_triangulation_residual_rad
            for f in goal_hypotheses(det.goals, self.field, ekf._hv[k, 1], p.sigma_bearing):
                if f.residual_rad <= max_res:
                    tri = f
                    break
        goal = None if tri is None else (tri.pose, tri.cov)
        ff = self._fixer.fix(ekf, pts, t, k, goal, not self.ambiguous)
        vision_pose = ff.pose if tri is None else tri.pose
        if not ff.lines and goal is None:  # no fix: one more miss
            return self._decide(ff.x_ref, {}, {}, False, True, ff.info, None)
        if not ff.pending:  # the kernel gated the fixes (and taught the calibration, if it could)
            got = ekf.commit(t, ff.status, ff.d2, ff.prior, ff.post, ff.newest)
            if ff.tilt is not None:
                self.calibration.tilt = ff.tilt
                self.calibration.frames_used += 1
            if goal is None:
                results = {"lines": got[0]}
            elif ff.lines:
                results = {"goals": got[0], "lines": got[1]}
            else:
                results = {"goals": got[0]}
            if ff.newest is not None:  # accepted: _decide's first branch, without its lesson
                self._clear_misses()
                return VisionReport(vision_pose, results)
            fixes = _fixes(goal, (ff.pose, ff.cov) if ff.lines else None)
            return self._decide(ff.x_ref, fixes, results, False, True, None, vision_pose)
        # The fit may leave a direction unconstrained: eigh decides, the filter in NumPy.
        z = observable_part(ff.pose, ff.cov, ff.x_ref, p.unobservable_std_m) if ff.lines else None
        fixes = _fixes(goal, None if z is None else (z, ff.cov))
        got = ekf.update_all(list(fixes.values()), t)
        accepted = any(r.accepted for r in got)
        results = dict(zip(fixes, got, strict=True))
        return self._decide(ff.x_ref, fixes, results, accepted, True, ff.info, vision_pose)

    def _clear_misses(self) -> None:
        """An accepted fix: the misses and the rejected innovations start again."""
        self._misses = 0
        if self._rejected_innovations:
            self._rejected_innovations.clear()
            self._rejected_covs.clear()

    def _decide(
        self,
        x_ref: NDArray,
        fixes: dict[str, tuple[NDArray, NDArray]],
        results: dict[str, UpdateResult],
        accepted: bool,
        tried: bool,
        frame_info: tuple[NDArray, NDArray] | None,
        vision_pose: NDArray | None,
    ) -> VisionReport:
        """The end of a tracking frame: what the filter made of its ``fixes`` (``results``,
        ``accepted`` if any of them was) teaches the calibration, clears the misses, or counts
        one more miss (covariance inflated, robot lost)."""
        p = self.params
        if accepted:
            if (
                frame_info is not None
                and "lines" in results
                and results["lines"].accepted
                and not self.ambiguous
                and self.ekf.confidence >= p.calibration.min_confidence
            ):
                self.calibration.learn(frame_info)
            self._clear_misses()
        elif tried:
            self._misses += 1
            if fixes:
                best = min(fixes, key=lambda k: results[k].d2)
                y = fixes[best][0] - x_ref
                y[2] = wrap_pi(y[2])
                self._rejected_innovations.append(y)
                self._rejected_covs.append(fixes[best][1])
            if self._misses >= p.inflate_after and self._consistent_rejections():
                # Fixes keep failing the gate and agree with each other: the odometry has
                # slipped more than its covariance admits. Widen the filter before giving up.
                # (Outliers scatter, so they do not trigger this.)
                self.ekf.inflate(p.inflate_factor)
            if self._misses >= p.lost_after:
                self.lost = True
                self._candidates = []
        return VisionReport(vision_pose, results)

    def _relocalize(
        self,
        t: float,
        tris: list[TriangulationFix],
        pts: NDArray | None,
        weights: NDArray | None,
        x_ref: NDArray,
    ) -> VisionReport:
        p = self.params
        self._lost_frames += 1
        hyps: list[NDArray] = []
        distinct = False  # does hyps[0] stand out (well constrained, clearly the best)?
        if tris:
            # Coloured goals: one fix; white goals: a pose and its mirror, one hypothesis.
            pose = tris[0].pose
            if pts is not None:
                fit = match_checked(pts, weights, pose, self.dmap, p.lines)
                if fit.inlier_fraction >= p.min_inliers:
                    pose = fit.pose
            hyps.append(self._canonical(pose, x_ref))
            distinct = True
        elif pts is not None:
            # Trust the odometry heading for a while; if no hypothesis is confirmed with it (the
            # robot was turned while carried), search all headings (the mirror tie is then a
            # coin toss on a symmetric field).
            hinted = self._heading_trusted and self._lost_frames < p.hint_frames
            hint = float(x_ref[2]) if hinted else None
            fits: list[LineMatch] = global_hypotheses(
                pts, self.field, self.dmap, self.rng, hint, p.reloc, p.lines
            )
            fits = [f for f in fits if f.inlier_fraction >= p.min_inliers]
            if self.symmetric and hint is None:
                # A pose and its mirror explain the lines alike: one hypothesis, told by its
                # member nearer the odometry heading; the runner-up is the best other pose.
                fits = self._mirror_pairs(fits, x_ref)
            hyps += [f.pose for f in fits[:4]]
            if fits:
                std = float(np.sqrt(np.max(np.linalg.eigvalsh(fits[0].cov[:2, :2]))))
                margin = fits[1].error - fits[0].error if len(fits) > 1 else np.inf
                distinct = std <= p.reloc_max_std_m and margin >= p.reloc_error_margin
        # Carry the candidates forward by odometry and look for them among the new hypotheses.
        # Only a frame in which a candidate is the distinct best counts towards confirming it:
        # seeing a single straight line, a pose slides along it consistently with odometry.
        kept: list[_Candidate] = []
        used = [False] * len(hyps)
        for c in self._candidates:
            pred = compose(c.pose, self.ekf.motion_between(c.t, t))
            for k, h in enumerate(hyps):
                if (
                    not used[k]
                    and np.hypot(*(h[:2] - pred[:2])) < 0.3
                    and abs(wrap_pi(h[2] - pred[2])) < 0.2
                ):
                    used[k] = True
                    kept.append(_Candidate(h, t, c.streak + int(k == 0 and distinct)))
                    break
        kept += [
            _Candidate(h, t, int(k == 0 and distinct)) for k, h in enumerate(hyps) if not used[k]
        ]
        self._candidates = kept
        best = max(kept, key=lambda c: c.streak, default=None)
        if best is None or best.streak < p.confirm_frames:
            return VisionReport(hyps[0] if hyps else None, {})
        found = best.pose
        self.ambiguous = False
        if self.symmetric:
            # Which half: the odometry heading tells a pose from its mirror if the robot was
            # not turned while lost; otherwise both stand until the team's cues resolve them
            # (resolve_mirror), the member in the robot's own half first (where a referee puts
            # a robot down).
            dh = abs(wrap_pi(float(found[2]) - float(x_ref[2])))
            if not (self._heading_trusted and dh <= p.reloc.heading_window_rad + 0.2):
                self.ambiguous = True
                if self.own_half_sign and float(found[0]) * self.own_half_sign < 0:
                    found = mirror_pose(found)
        now_pose = compose(found, self.ekf.motion_between(t, self.ekf.t))
        self.ekf.reset(now_pose, np.diag(np.square(p.init_std)), self.ekf.t)
        self.lost, self._misses, self._candidates, self._lost_frames = False, 0, [], 0
        self._heading_trusted = True
        self.relocalizations += 1
        return VisionReport(found, {}, relocalized=True)

    def _canonical(self, pose: NDArray, x_ref: NDArray) -> NDArray:
        """On a symmetric field, of ``pose`` (3,) and its mirror the one whose heading is
        nearer the odometry heading ``x_ref[2]``; elsewhere ``pose``."""
        if not self.symmetric:
            return pose
        if abs(wrap_pi(float(pose[2]) - float(x_ref[2]))) > np.pi / 2:
            return mirror_pose(pose)
        return pose

    def _mirror_pairs(self, fits: list[LineMatch], x_ref: NDArray) -> list[LineMatch]:
        """``fits`` (best first) with each pose replaced by :meth:`_canonical` and a fit
        dropped when it is the mirror (or a copy) of a better one."""
        out: list[LineMatch] = []
        for f in fits:
            pose = self._canonical(f.pose, x_ref)
            if all(
                np.hypot(*(pose[:2] - o.pose[:2])) > 0.3 or abs(wrap_pi(pose[2] - o.pose[2])) > 0.3
                for o in out
            ):
                out.append(dataclasses.replace(f, pose=pose))
        return out

    # ------------------------------------------------------------ which half
    def resolve_mirror(self, flip: bool) -> None:
        """The mirror ambiguity settled from outside (the team's cues, the rule positions):
        ``flip`` moves the estimate to its 180-degree mirror (the covariance rotated with it,
        the replay history restarted there); either way :attr:`ambiguous` is cleared. Nothing
        happens while the robot is lost."""
        if self.lost:
            return
        if flip:
            m = np.diag([-1.0, -1.0, 1.0])
            self.ekf.reset(mirror_pose(self.ekf.x), m @ self.ekf.P @ m, self.ekf.t)
            self.mirror_flips += 1
        self.ambiguous = False
        self._estimate = None

    def _consistent_rejections(self) -> bool:
        """Whether the last ``inflate_after`` rejected innovations agree with each other."""
        n = self.params.inflate_after
        if len(self._rejected_innovations) < n:
            return False
        ys = np.array(list(self._rejected_innovations)[-n:])
        spread_xy = np.max(np.hypot(*(ys[:, None, :2] - ys[None, :, :2]).transpose(2, 0, 1)))
        spread_h = np.max(np.abs(wrap_pi(ys[:, None, 2] - ys[None, :, 2])))
        if spread_xy <= self.params.inflate_spread_m and spread_h <= 0.1:
            return True
        # Or they agree within their own covariances: fixes on far or parallel lines are loose
        # in some direction, and scatter there without disagreeing.
        rs = list(self._rejected_covs)[-n:]
        gate = self.params.ekf.gate_chi2
        for i in range(n):
            for j in range(i + 1, n):
                d = ys[i] - ys[j]
                d[2] = wrap_pi(float(d[2]))
                if not float(d @ np.linalg.solve(rs[i] + rs[j], d)) <= gate:
                    return False
        return True

    # ------------------------------------------------------------ output
    def estimate(self) -> LocalizationEstimate:
        """The current pose estimate, covariance and confidence.

        The agent asks every control tick, far more often than the state changes: the estimate
        is made once per change of the filter (its ``revision``) or of ``lost``, and the same
        object, with read-only arrays, is returned until then.
        """
        est, ekf = self._estimate, self.ekf
        if (
            est is None
            or self._estimate_revision != ekf.revision
            or est.lost != self.lost
            or est.ambiguous != self.ambiguous
        ):
            pose, cov = ekf.x.copy(), ekf.P.copy()
            pose.setflags(write=False)
            cov.setflags(write=False)
            conf = 0.0 if self.lost else ekf.confidence
            if self.ambiguous:
                conf = min(conf, self.params.ambiguous_confidence)
            est = LocalizationEstimate(ekf.t, pose, cov, conf, self.lost, self.ambiguous)
            self._estimate, self._estimate_revision = est, ekf.revision
        return est


def _fixes(
    goal: tuple[NDArray, NDArray] | None, lines: tuple[NDArray, NDArray] | None
) -> dict[str, tuple[NDArray, NDArray]]:
    """A frame's fixes by kind, each ``(pose, cov)`` (FCS; m, rad), the goals' first; the
    kinds the frame has none of left out."""
    fixes = {}
    if goal is not None:
        fixes["goals"] = goal
    if lines is not None:
        fixes["lines"] = lines
    return fixes


class _OdometryRows(NamedTuple):
    """What one :func:`_step_direct` call left for the next: the states it made, one per
    localizer, and the stacked rows they hold (rim distances (k, n) and poses (k, 3), their
    rows the states' arrays; the direct method's reference rim distances (k, n) and headings
    (k,), as the states hold them)."""

    states: list[OdometryState]
    rim: NDArray[np.float64]
    poses: NDArray[np.float64]
    rim0: NDArray[np.float64]
    theta0: NDArray[np.float64]


def _step_direct(locs: Sequence[Localizer], t: float, counts: NDArray) -> list[bool | None]:
    """One plain direct-method step of each of ``locs`` (one encoder set; see
    :meth:`Localizer._plain_step`) with its encoder counts ``counts`` (k, n) at ``t`` (s): the
    odometry of all in one compiled call, then each filter's prediction. Per localizer: True
    (taken), False (the filter rejected the increment, counted as its own path counts it) or
    None (the frame failed the speed check: nothing changed, for its own path to reject).

    The same localizers step together every frame: when each still holds the state the last
    call made, that call's stacked rows are this one's inputs (kept on ``locs[0]``), not
    stacked again from the states (the same floats)."""
    states = [loc.odometry.state for loc in locs]
    wheels = [loc.odometry.wheels for loc in locs]
    q, inv, rel_noise, q_tick = _wheel_rows(wheels)
    rim = counts.astype(np.float64) * q  # (k, n) rim distances (m), as rim_distances
    dts = [t - st.t for st in states]
    k = len(locs)
    kept = locs[0]._odometry_rows
    if kept is not None and len(kept.states) == k and all(map(operator.is_, kept.states, states)):
        prev_rim, rim0, theta0, pose = kept.rim, kept.rim0, kept.theta0, kept.poses
    else:
        prev_rim = np.array([st.rim for st in states])
        rim0 = np.array([st.rim0 for st in states])
        theta0 = np.array([st.theta0 for st in states])
        pose = np.array([st.pose for st in states])
    poses, deltas, covs, speeds = (
        np.empty((k, 3)),
        np.empty((k, 3)),
        np.empty((k, 3, 3)),
        np.empty(k),
    )
    _direct_rows(
        rim,
        prev_rim,
        rim0,
        theta0,
        pose,
        inv,
        rel_noise,
        q_tick,
        np.array(dts),
        poses,
        deltas,
        covs,
        speeds,
    )
    out: list[bool | None] = []
    made: list[OdometryState] = []
    for j, (loc, st, w, speed) in enumerate(
        zip(locs, states, wheels, speeds.tolist(), strict=True)
    ):
        if speed > w.max_rim_speed:
            out.append(None)
            continue
        new = OdometryState(t, poses[j], rim[j], st.rim0, st.theta0)
        loc.odometry.state = new
        made.append(new)
        try:  # t is checked (_plain_step), deltas and covs are float rows
            loc.ekf._push(t, deltas[j], covs[j], dts[j])
        except LocalizationInputError as err:
            loc.rejected_sensor_frames += 1
            loc.last_rejection = str(err)
            out.append(False)
            continue
        out.append(True)
    # Kept only if every localizer took its row (a skipped one holds its old state).
    locs[0]._odometry_rows = (
        _OdometryRows(made, rim, poses, rim0, theta0) if len(made) == k else None
    )
    return out


def _wheel_rows(
    wheels: Sequence[EncoderWheels],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The constant rows :func:`_direct_rows` takes for the encoder sets ``wheels`` (k): tick
    lengths (k, 1) (m), ``W+`` (k, 3, n), noises (k,) and tick lengths (k,) (m); stacked once
    per sequence of sets (looked up by identity: the same localizers step every frame)."""
    key = tuple(map(id, wheels))
    hit = _WHEEL_ROWS.get(key)
    if hit is None or any(a is not b for a, b in zip(hit[0], wheels, strict=True)):
        if len(_WHEEL_ROWS) > 64:
            _WHEEL_ROWS.clear()
        q = np.array([[w.metres_per_tick] for w in wheels])
        rows = (
            q,
            np.array([w.geometry.inverse for w in wheels]),
            np.array([w.rel_noise for w in wheels]),
            q[:, 0].copy(),
        )
        hit = (tuple(wheels), rows)
        _WHEEL_ROWS[key] = hit
    return hit[1]


_WHEEL_ROWS: dict[
    tuple[int, ...],
    tuple[
        tuple[EncoderWheels, ...],
        tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    ],
] = {}

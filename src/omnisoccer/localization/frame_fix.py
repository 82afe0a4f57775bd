"""The localizer's common path for one camera frame in one compiled call.

While tracking, every frame with enough line points goes through the same steps, each of
them a compiled kernel of its own module::

    points corrected by the mirror's fixed tilt        mirror_calibration._correct
    their matching weights                             line_noise._line_weights
    the line fix (fit, frame tilt, refit)              mirror_calibration._line_fix
    its observable part (the bound's common case)      localizer.observable_part
    goal fix and line fix moved, gated, replayed       pose_filter._fixes_at

:meth:`FrameFixer.fix` runs them as one call (:func:`_frame_fix`), the filter's replay history
changed in place, and hands back what the localizer decides on (the fix, the frame's tilt
information, each fix's gate decision, the filter's new state for :meth:`PoseEkf.commit
<omnisoccer.localization.pose_filter.PoseEkf.commit>`). A line fix whose covariance needs
the eigenvalues (a direction the lines may leave unconstrained) stops before the filter,
which is then left untouched: the localizer finishes that frame in NumPy as before.
The same floats as the steps one by one: the kernel calls the very kernels they call (the
fits' gradient, most of its time, in ``line_matching._grad_cols``' vectorised loops).

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.localization.frame_fix_reference``.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.localization.line_matching import (
    _HESSIAN_STEPS,
    DistanceMap,
    LineMatchParams,
    _kernel_constants,
    _subsample_index,
)
from omnisoccer.localization.line_noise import _SIGMA_REF, _line_weights
from omnisoccer.localization.mirror_calibration import (
    _MIN_ELEVATION,
    MirrorCalibration,
    _correct,
    _learn,
    _line_fix,
)
from omnisoccer.localization.pose_filter import PoseEkf, _fixes_at

# The scalar settings, one float array for the kernel: the index of each.
F_CORRECT = 0  # 1: correct the points by the fixed tilt (calibration on), 0: as read
F_HEIGHT = 1  # the camera's height (m)
F_MIN_ELEV = 2  # rays flatter than this are not corrected further (rad)
F_SIGMA_REF = 3  # the line noise of a point 0.5 m away (m): weight 1
F_FIT_MIN_INLIERS = 4  # the first fit's inlier share for a frame tilt (inf: no tilt)
F_INV_S2 = 5  # 1 / point_sigma_m^2 of the calibration (m^-2)
F_MAX_RES = 6  # the calibration's max_residual_m (m)
F_TILT_MAX_POINTS = 7  # the calibration's max_points
F_TILT_MIN_POINTS = 8  # the calibration's min_points
F_FIT_MAX_POINTS = 9  # the matcher's max_points
F_FEW_POINTS = 10  # the matcher's few_points
F_ITERS = 11  # RPROP iterations with at least few_points points
F_ITERS_FEW = 12  # ... with fewer
F_C = 13  # the error kernel's c (m)
F_COV_FLOOR = 14  # the covariance's eigenvalue floor (scaled coordinates)
F_SYS_VAR = 15  # systematic_m^2 (m^2)
F_MIN_INLIERS = 16  # the localizer's min_inliers: a line fix with fewer is a failure
F_OBS_LIM = 17  # unobservable_std_m^2 (m^2)
F_GATE = 18  # the filter's chi-square gate
F_LEARN = 19  # 1: a trusted frame teaches the fixed tilt (calibration on), 0: never
F_MIN_CONFIDENCE = 20  # ... if the filter's confidence after the update is at least this
F_CONFIDENCE_REF2 = 21  # the filter's confidence_ref_m^2 (m^2)
F_FRAME_VAR = 22  # the frame tilt's variance (rad^2)
F_FORGETTING = 23  # the fixed tilt's forgetting factor
F_MAX_TILT = 24  # the fixed tilt's largest norm (rad)
F_SIZE = 25


# The kernel's array outputs, one (6, 4, 3) float buffer the caller allocates (the fields of
# FrameFix are views of it): block b holds a state or fix (3,) in row 0 and its covariance
# (3, 3) in rows 1-3. Returned as one buffer, not as 14 arrays, since numba boxes every array
# it returns (about 1 us each).
B_X_REF = 0  # the filter's state at the capture time (row 0)
B_LINES = 1  # the line fix and its covariance
B_PRIOR = 2  # the filter's state before the last finite fix
B_POST = 3  # ... after the last accepted one
B_NEWEST = 4  # ... the newest, after the replay
B_TILT = 5  # row 0 [:2]: the new fixed tilt (rad); rows 1-2 [:2]: A (2, 2); row 3 [:2]: b (2,)
B_SHAPE = (6, 4, 3)


class FrameFix(NamedTuple):
    """What :meth:`FrameFixer.fix` did with one frame (a named tuple: made every frame; its
    arrays are views of one buffer made for the frame, never written again).

    Attributes:
        x_ref: (3,) the filter's state at the capture time, the fit's start (m, rad, FCS).
        pose, cov: the line fix (3,) and its covariance (3, 3).
        inlier_fraction: the fix's inlier share.
        info: the frame's tilt information ``(A (2, 2), b (2,))`` for
            :meth:`MirrorCalibration.learn`, or None.
        lines: the line fix has at least ``min_inliers`` (it went to the filter, unless
            ``pending``).
        pending: the fix's observable part needs the eigenvalues: the filter was not touched,
            the caller finishes the frame (``localizer.observable_part``,
            :meth:`PoseEkf.update_all`).
        status, d2: per fix sent to the filter (the goals' first, if any, then the lines'):
            0 not finite, 1 outlier, 2 accepted, and its Mahalanobis distance squared (NaN if
            not finite); tuples of Python numbers.
        prior, post, newest: the filter's states for :meth:`PoseEkf.commit` (newest None: no
            fix accepted).
        tilt: the calibration's new fixed tilt (2,) (rad) if the frame taught it, else None
            (its running sums are updated already; the caller sets ``tilt`` and counts it).
    """

    x_ref: NDArray[np.float64]
    pose: NDArray[np.float64]
    cov: NDArray[np.float64]
    inlier_fraction: float
    info: tuple[NDArray[np.float64], NDArray[np.float64]] | None
    lines: bool
    pending: bool
    status: tuple[int, ...]
    d2: tuple[float, ...]
    prior: tuple[NDArray[np.float64], NDArray[np.float64]]
    post: tuple[NDArray[np.float64], NDArray[np.float64]]
    newest: tuple[NDArray[np.float64], NDArray[np.float64]] | None
    tilt: NDArray[np.float64] | None


class FrameFixer:
    """One localizer's :func:`_frame_fix`, its constants made once.

    Args:
        dmap: the field's distance map.
        lines: the matcher's settings.
        calibration: the robot's mirror calibration (its settings; the tilt is read per frame).
        min_inliers: a line fix with a smaller inlier share is a failure.
        unobservable_std_m: see ``LocalizerParams.unobservable_std_m`` (m).
        gate_chi2: the filter's gate.
        confidence_ref_m: the filter's ``confidence_ref_m`` (m).
    """

    def __init__(
        self,
        dmap: DistanceMap,
        lines: LineMatchParams,
        calibration: MirrorCalibration,
        min_inliers: float,
        unobservable_std_m: float,
        gate_chi2: float,
        confidence_ref_m: float,
    ) -> None:
        cp = calibration.params
        steps, max_steps, scale, k = _kernel_constants(lines)
        fc = np.zeros(F_SIZE)
        fc[F_CORRECT] = 1.0 if cp.enabled else 0.0
        fc[F_HEIGHT] = cp.camera_height_m
        fc[F_MIN_ELEV] = _MIN_ELEVATION
        fc[F_SIGMA_REF] = _SIGMA_REF
        # Enabled or not, one compiled variant; disabled: no tilt (the first fit alone).
        fc[F_FIT_MIN_INLIERS] = float(min_inliers) if cp.enabled else np.inf
        fc[F_INV_S2] = 1.0 / cp.point_sigma_m**2
        fc[F_MAX_RES] = cp.max_residual_m
        fc[F_TILT_MAX_POINTS] = cp.max_points
        fc[F_TILT_MIN_POINTS] = cp.min_points
        fc[F_FIT_MAX_POINTS] = lines.max_points
        fc[F_FEW_POINTS] = lines.few_points
        fc[F_ITERS] = lines.iterations
        fc[F_ITERS_FEW] = lines.iterations_few
        fc[F_C] = lines.c
        fc[F_COV_FLOOR] = k
        fc[F_SYS_VAR] = lines.systematic_m**2
        fc[F_MIN_INLIERS] = min_inliers
        fc[F_OBS_LIM] = unobservable_std_m * unobservable_std_m
        fc[F_GATE] = gate_chi2
        fc[F_LEARN] = 1.0 if cp.enabled else 0.0
        fc[F_MIN_CONFIDENCE] = cp.min_confidence
        fc[F_CONFIDENCE_REF2] = confidence_ref_m**2
        fc[F_FRAME_VAR] = calibration._frame_cov[0, 0]
        fc[F_FORGETTING] = cp.forgetting
        fc[F_MAX_TILT] = calibration._cap
        self.fc = fc
        self.dmap = dmap
        self.inv_res = 1.0 / dmap.resolution
        self.calibration = calibration
        self.steps, self.max_steps, self.scale = steps, max_steps, scale

    def fix(
        self,
        ekf: PoseEkf,
        points_rcs: NDArray[np.float64],
        t_z: float,
        k: int,
        goal: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
        may_learn: bool,
    ) -> FrameFix:
        """One frame's line fix and filter update in one compiled call (see module docs).

        Args:
            ekf: the filter; its replay history is changed in place when a fix is accepted
                (the caller then hands the result to :meth:`PoseEkf.commit`).
            points_rcs: (k, 2) the frame's line points as read (m, RCS), checked (finite),
                at least 3 of them.
            t_z: the capture time (s), checked against the filter.
            k: the filter's history row for ``t_z`` (:meth:`PoseEkf.fix_row`).
            goal: the goals' fix ``(z (3,), R (3, 3))``, applied before the lines', or None.
            may_learn: the frame may teach the calibration (the localizer's half is known);
                it does if its line fix is accepted, it has tilt information and the
                filter's confidence after the update is high enough (the calibration's
                running sums change in place; the new tilt comes back in ``tilt``).
        """
        dmap, cal = self.dmap, self.calibration
        if goal is None:  # the kernel's own placeholders, C arrays already
            zg, rg = _NO_GOAL_Z, _NO_GOAL_R
        else:
            zg, rg = kernel_array(goal[0]), kernel_array(goal[1])
        recent = ekf._recent  # the gate decisions the confidence counts, oldest first
        n_recent = len(recent)
        first = recent[0] if n_recent else False
        second = recent[1] if n_recent > 1 else False
        buf = np.empty(B_SHAPE)
        inl, have_info, lines, pending, n, st0, st1, d0, d1, changed, learnt = _frame_fix(
            dmap.grid,
            dmap.x0,
            dmap.y0,
            self.inv_res,
            kernel_array(points_rcs),
            kernel_array(cal.tilt),
            self.fc,
            self.steps,
            self.max_steps,
            _HESSIAN_STEPS,
            self.scale,
            cal._frame_inv,
            goal is not None,
            zg,
            rg,
            ekf._hs,
            ekf._hv,
            ekf._hm,
            ekf._hi,
            float(t_z),
            int(k),
            ekf._consts,
            bool(may_learn),
            n_recent,
            ekf._n_recent_accepted,
            recent.maxlen,
            first,
            second,
            cal._info,
            cal._vec,
            cal._prior,
            buf,
        )
        info = None
        if have_info:  # copies: the (2, 2) block of the buffer is not contiguous
            info = (buf[B_TILT, 1:3, :2].copy(), buf[B_TILT, 3, :2].copy())
        return FrameFix(
            buf[B_X_REF, 0],
            buf[B_LINES, 0],
            buf[B_LINES, 1:],
            inl,
            info,
            lines,
            pending,
            (st0, st1)[:n],
            (d0, d1)[:n],
            (buf[B_PRIOR, 0], buf[B_PRIOR, 1:]),
            (buf[B_POST, 0], buf[B_POST, 1:]),
            (buf[B_NEWEST, 0], buf[B_NEWEST, 1:]) if changed else None,
            buf[B_TILT, 0, :2] if learnt else None,
        )


_NO_GOAL_Z = np.zeros(3)
_NO_GOAL_R = np.eye(3)


@numba.njit(cache=True)
def _frame_fix(
    grid,
    x0,
    y0,
    inv_res,
    pts,
    tilt,
    fc,
    steps0,
    max_steps,
    hess_steps,
    scale,
    f_inv,
    has_goal,
    zg,
    rg,
    hs,
    hv,
    hm,
    hi,
    t_z,
    k,
    consts,
    may_learn,
    n_recent,
    n_accepted,
    window,
    first,
    second,
    info,
    vec,
    prior,
    out,
):  # pragma: no cover - compiled
    """:meth:`FrameFixer.fix`'s one call (readable twin: ``frame_fix_reference
    .frame_fix_reference``): at history row ``k``, the points corrected by ``tilt`` (2,) if
    ``fc[F_CORRECT]`` and the tilt is not zero, weighted, fitted by ``_line_fix`` from the
    row's state; with at least ``min_inliers`` and an observable part the bound settles, the
    goals' fix (if ``has_goal``) and the line fix through ``_fixes_at``.

    Writes the arrays into ``out`` (``B_SHAPE``, laid out by the ``B_*`` blocks: x_ref; the
    line fix and its covariance; the filter's prior, posterior and newest states; the new
    fixed tilt and the frame's tilt information A, b) and returns the scalars (inlier share,
    have info, lines, pending, the number n of fixes sent to the filter, the first two
    fixes' status and d2 (0 and NaN past n), any accepted, the calibration taught).
    """
    x_ref = hv[k, 1].copy()
    h, min_elev = fc[F_HEIGHT], fc[F_MIN_ELEV]
    fit_max = int(fc[F_FIT_MAX_POINTS])
    if pts.shape[0] > fit_max and (
        fit_max == int(fc[F_TILT_MAX_POINTS]) or fc[F_FIT_MIN_INLIERS] == np.inf
    ):
        # The fit, the frame's tilt and the refit all read the same evenly spread subset:
        # taken first, the point-wise correction and weights skip the points none of them
        # reads (the same floats for the rest).
        idx = _subsample_index(pts.shape[0], fit_max)
        sub = np.empty((fit_max, 2))
        for j in range(fit_max):
            sub[j, 0], sub[j, 1] = pts[idx[j], 0], pts[idx[j], 1]
        pts = sub
    if fc[F_CORRECT] != 0.0 and (tilt[0] != 0.0 or tilt[1] != 0.0):
        q = _correct(pts, tilt[0], tilt[1], h, min_elev)
    else:
        q = pts
    w = _line_weights(q, fc[F_SIGMA_REF])
    many = min(q.shape[0], fit_max) >= fc[F_FEW_POINTS]
    iters = int(fc[F_ITERS]) if many else int(fc[F_ITERS_FEW])
    have_info, a, b, pose, cov, _, inl, _ = _line_fix(
        grid,
        x0,
        y0,
        inv_res,
        q,
        w,
        x_ref,
        fc[F_FIT_MIN_INLIERS],
        h,
        fc[F_INV_S2],
        fc[F_MAX_RES],
        int(fc[F_TILT_MAX_POINTS]),
        int(fc[F_TILT_MIN_POINTS]),
        f_inv,
        min_elev,
        fit_max,
        fc[F_C],
        steps0,
        max_steps,
        iters,
        hess_steps,
        fc[F_COV_FLOOR],
        scale,
        fc[F_SYS_VAR],
    )
    lines = inl >= fc[F_MIN_INLIERS]
    pending = False
    if lines:
        # observable_part's bound: both eigenvalues at most the larger absolute row sum.
        r00, r10, r11 = abs(cov[0, 0]), abs(cov[1, 0]), abs(cov[1, 1])
        pending = not max(r00 + r10, r10 + r11) < 0.999 * fc[F_OBS_LIM]
    n = 0
    zs, rs = np.empty((2, 3)), np.empty((2, 3, 3))
    if not pending:
        if has_goal:
            zs[n] = zg
            rs[n] = rg
            n += 1
        if lines:
            zs[n] = pose
            rs[n] = cov
            n += 1
    status, d2s, x_prior, p_prior, x_post, p_post, changed, x, p = _fixes_at(
        hs, hv, hm, hi, k, t_z, zs, rs, n, fc[F_GATE], consts
    )
    # The calibration learns from a frame whose line fix the filter accepted, with the
    # filter's confidence after the update (PoseEkf.confidence: the acceptance share of the
    # recent decisions, these appended, over 1 + position variance / ref^2) high enough.
    learnt = False
    tilt_new = tilt.copy()
    if fc[F_LEARN] != 0.0 and may_learn and have_info and lines and n > 0 and status[n - 1] == 2:
        n_rec, n_acc, dropped = n_recent, n_accepted, 0
        for i in range(n):
            if status[i] == 0:
                continue
            if n_rec == window:  # the oldest decision drops out
                n_acc -= (first if dropped == 0 else second) * 1
                dropped += 1
            else:
                n_rec += 1
            n_acc += 1 if status[i] == 2 else 0
        acceptance = n_acc / n_rec
        confidence = acceptance / (1.0 + (p[0, 0] + p[1, 1]) / fc[F_CONFIDENCE_REF2])
        if confidence >= fc[F_MIN_CONFIDENCE]:
            tilt_new = _learn(
                info, vec, tilt, a, b, fc[F_FRAME_VAR], prior, fc[F_FORGETTING], fc[F_MAX_TILT]
            )
            learnt = True
    out[B_X_REF, 0] = x_ref
    out[B_LINES, 0] = pose
    out[B_LINES, 1:] = cov
    out[B_PRIOR, 0] = x_prior
    out[B_PRIOR, 1:] = p_prior
    out[B_POST, 0] = x_post
    out[B_POST, 1:] = p_post
    out[B_NEWEST, 0] = x
    out[B_NEWEST, 1:] = p
    out[B_TILT, 0, :2] = tilt_new
    out[B_TILT, 1:3, :2] = a
    out[B_TILT, 3, :2] = b
    st0, st1, d0, d1 = 0, 0, np.nan, np.nan
    if n > 0:
        st0, d0 = status[0], d2s[0]
    if n > 1:
        st1, d1 = status[1], d2s[1]
    return inl, have_info, lines, pending, n, st0, st1, d0, d1, changed, learnt

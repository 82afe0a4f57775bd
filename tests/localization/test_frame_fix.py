"""The localizer's one-call frame (localization/frame_fix.py): its kernels equal their NumPy
twins, and the localizer gives the floats of the steps called one by one, to the bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.detections import Detections
from omnisoccer.localization import Localizer, LocalizerParams
from omnisoccer.localization import frame_fix as ff
from omnisoccer.localization import pose_filter as kf
from omnisoccer.localization import pose_filter_reference as ref
from omnisoccer.localization.frame_fix_reference import frame_fix_reference
from omnisoccer.localization.line_matching import (
    _HESSIAN_STEPS,
    _kernel_constants,
    distance_map_for,
)
from omnisoccer.localization.line_noise import _SIGMA_REF
from omnisoccer.localization.mirror_calibration import (
    MirrorCalibration,
    MirrorCalibrationParams,
    _learn,
    _learn_solve,
    _learn_update,
)
from omnisoccer.sim.camera.synthetic import SyntheticDetector
from tests.localization.loc_synth import sensor_run

ROBOT = load_robot("omni3")
TIGHT = {"rtol": 1e-10, "atol": 1e-13}
Q_T, P_MAX = np.array(kf.EkfParams().q_per_s), np.array(kf.EkfParams().p_max)
CALIBRATING = LocalizerParams(
    refine_vision_pose=False, calibration=MirrorCalibrationParams(enabled=True)
)


def _cov(rng, scale):
    a = rng.normal(0, scale, (3, 3))
    return a @ a.T + 1e-6 * np.eye(3)


def _history(rng, n=14):
    """A history of odometry steps every 10 ms (stamps from 0.5 s), with states."""
    hs = np.column_stack([0.5 + 0.01 * np.arange(n), np.full(n, 0.01)])
    hv = rng.normal(0, 0.05, (n, 2, 3))
    hv[:, 1] = rng.normal(0, 1.0, (n, 3))
    hm = np.array([[_cov(rng, 0.01), _cov(rng, 0.05)] for _ in range(n)])
    return hs, hv, hm


def _filter_with_history(rng, n=14) -> kf.PoseEkf:
    ekf = kf.PoseEkf(rng.normal(0, 1, 3), _cov(rng, 0.05), 0.5)
    for j in range(1, n):
        ekf.predict(0.5 + 0.01 * j, rng.normal(0, 0.05, 3), _cov(rng, 0.01))
    return ekf


def test_the_moved_fix_is_the_filters_own_and_its_twins():
    """The compiled move of a fix to its history row gives PoseEkf._moved_to_row's bits (the
    covariance turned by NumPy's BLAS product in both) and agrees with its twin."""
    rng = np.random.default_rng(91)
    kinds = set()
    for _ in range(300):
        ekf = _filter_with_history(rng)
        t_z = 0.5 + rng.uniform(0.0, 0.14)
        k = ekf.fix_row(t_z)
        z, r = np.array([*rng.normal(0, 2, 2), rng.uniform(-4, 4)]), _cov(rng, 0.1)
        hs, hv, hm, hi = ekf._hs, ekf._hv, ekf._hm, ekf._hi
        got = kf._moved(hs, hv, hm, hi, k, t_z, z, r)
        want = ekf._moved_to_row(z, r, t_z, k)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        twin = ref.moved_reference(hs, hv, hm, hi, k, t_z, z, r)
        np.testing.assert_allclose(got[0], twin[0], **TIGHT)
        np.testing.assert_allclose(got[1], twin[1], **TIGHT)
        kinds.add("same" if np.array_equal(got[0], z) else "moved")
    assert kinds == {"same", "moved"}


@pytest.mark.parametrize("n_fix", [1, 2])
def test_the_fixes_of_a_frame_are_update_all_and_its_twin(n_fix):
    """The compiled update of a frame's fixes gives what PoseEkf.update_all gives (the same
    bits: states, history, gate decisions) and agrees with its twin."""
    rng = np.random.default_rng(92 + n_fix)
    seen = set()
    for trial in range(150):
        seed = int(rng.integers(1 << 30))
        ekf = _filter_with_history(np.random.default_rng(seed))
        twin_ekf = _filter_with_history(np.random.default_rng(seed))  # the same filter
        t_z = 0.5 + rng.uniform(0.0, 0.13)
        k = ekf.fix_row(t_z)
        x_k = ekf._hv[k, 1]
        zs = np.array([x_k + rng.normal(0, 0.05 if trial % 4 else 2.0, 3) for _ in range(n_fix)])
        rs = np.array([_cov(rng, 0.05) for _ in range(n_fix)])
        if trial % 23 == 0:
            zs[0, 1] = np.nan
        want = twin_ekf.update_all(list(zip(zs, rs, strict=True)), t_z)
        hs0, hv0, hm0 = ekf._hs.copy(), ekf._hv.copy(), ekf._hm.copy()
        out = kf._fixes_at(
            ekf._hs, ekf._hv, ekf._hm, ekf._hi, k, t_z, zs, rs, n_fix, 11.34, ekf._consts
        )
        status, d2s, x_prior, p_prior, x_post, p_post, changed, x, p = out
        newest = (x, p) if changed else None
        got = ekf.commit(
            t_z, status.tolist(), d2s.tolist(), (x_prior, p_prior), (x_post, p_post), newest
        )
        for g, w in zip(got, want, strict=True):
            assert (g.accepted, g.reason, g.lag_s) == (w.accepted, w.reason, w.lag_s)
            assert g.d2 == w.d2 or (math.isnan(g.d2) and math.isnan(w.d2))
        for name in ("x", "P", "x_prior", "P_prior", "x_post", "P_post", "_hv", "_hm"):
            assert np.array_equal(getattr(ekf, name), getattr(twin_ekf, name)), name
        assert (ekf.confidence, ekf.acceptance) == (twin_ekf.confidence, twin_ekf.acceptance)
        tw = ref.fixes_at_reference(hs0, hv0, hm0, ekf._hi, k, t_z, zs, rs, 11.34, Q_T, P_MAX)
        assert list(status) == tw[0]
        np.testing.assert_allclose(d2s, tw[1], rtol=1e-9, equal_nan=True)
        for g, w in zip((x_prior, p_prior, x_post, p_post, x, p), tw[2:6] + tw[7:9], strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ekf._hv, tw[9][0], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ekf._hm, tw[9][1], rtol=1e-9, atol=1e-12)
        seen.update(int(s) for s in status)
    assert seen == {0, 1, 2}


def test_learning_in_one_call_is_learning_in_three():
    """The fused update of the fixed tilt gives the bits of its two kernels with NumPy's
    product between them."""
    rng = np.random.default_rng(93)
    cal = MirrorCalibration(MirrorCalibrationParams(enabled=True))
    info, vec, tilt = np.zeros((2, 2)), np.zeros(2), np.zeros(2)
    for _ in range(300):
        j = rng.normal(size=(60, 2)) * 10 ** rng.uniform(0, 1.5)
        a = j.T @ j * 400.0
        b = a @ (np.radians([0.2, -0.1]) + rng.normal(size=2) * 0.003)
        s2 = cal._frame_cov[0, 0]
        info_m, vec_m = _learn_solve(a, b, s2)
        want = _learn_update(info, vec, info_m, info_m @ tilt, vec_m, cal._prior, 0.998, 0.02)
        info2, vec2 = cal._info.copy(), cal._vec.copy()
        got = _learn(info2, vec2, cal.tilt.copy(), a, b, s2, cal._prior, 0.998, 0.02)
        cal._info, cal._vec = info2, vec2
        assert np.array_equal(got, want) and np.array_equal(info2, info)
        assert np.array_equal(vec2, vec)
        tilt = cal.tilt = want


def _stream(geo: FieldGeometry, seconds: float, seed: int, tilt_deg=(0.3, -0.2)):
    """Sensor frames and, every 7th, detections seen through a tilted mirror (delivered
    0.1 s late), some with an outlier pose, some with too few points, one very late."""
    rng = np.random.default_rng(seed)
    run = sensor_run(ROBOT, seconds, rng, stamp_jitter_s=0.0005, start=(-1.0, -0.5, 0.3))
    cam = SyntheticDetector(geo, np.random.default_rng(seed + 1))
    tilt = np.radians(tilt_deg)
    h = 0.7
    events = []
    queue = []
    for k, frame in enumerate(run.frames):
        now = run.t[k]
        events.append(("frame", frame, now))
        if k % 7 == 0:
            pose = run.poses[k]
            if k % 91 == 35:
                pose = pose + np.array([0.8, -0.5, 0.3])  # an outlier frame
            d = cam.detect(pose, frame.t)
            q = d.line_points_rcs
            r = np.hypot(q[:, 0], q[:, 1])
            b = np.arctan2(q[:, 1], q[:, 0])
            alpha = np.arctan2(h, r) + tilt[0] * np.cos(b) + tilt[1] * np.sin(b)
            q = np.column_stack([h / np.tan(alpha) * np.cos(b), h / np.tan(alpha) * np.sin(b)])
            if k % 63 == 14:
                q = q[:5]  # too few points: the goals alone
            d = dataclasses.replace(d, line_points_rcs=q)
            queue.append(d)
        while queue and queue[0].t <= now - 0.1 + 1e-9:
            events.append(("det", queue.pop(0), now))
        if k == 700:
            events.append(("det", dataclasses.replace(queue[0], t=now - 0.9), now))  # too old
    return events


@pytest.mark.parametrize(
    ("preset", "params"),
    [("persia2003", CALIBRATING), ("msl2024", CALIBRATING), ("persia2003", LocalizerParams())],
)
def test_the_one_call_frame_is_the_step_by_step_frame(preset, params):
    """Two localizers on one stream, one through the one-call frame, the other through the
    steps one by one (its filter's fix_row says every frame is older than the history): the
    same reports, estimates, calibration and counts, bit for bit."""
    geo = FieldGeometry(load_field(preset))
    start = np.array([-1.0, -0.5, 0.3])
    fast = Localizer(geo, ROBOT, np.random.default_rng(5), start, params=params)
    slow = Localizer(geo, ROBOT, np.random.default_rng(5), start, params=params)
    slow.ekf.fix_row = lambda t_z: None  # every frame takes the path written out
    kinds = set()
    misses = 0
    for kind, item, now in _stream(geo, 8.0, seed=3):
        if kind == "frame":
            assert fast.on_sensor_frame(item, now=now) == slow.on_sensor_frame(item, now=now)
            continue
        a, b = fast.on_detections(item, now=now), slow.on_detections(item, now=now)
        assert (a.rejected, a.relocalized) == (b.rejected, b.relocalized)
        assert (a.vision_pose is None) == (b.vision_pose is None)
        if a.vision_pose is not None:
            assert np.array_equal(a.vision_pose, b.vision_pose)
        assert a.results.keys() == b.results.keys()
        for name, ra in a.results.items():
            rb = b.results[name]
            assert (ra.accepted, ra.reason, ra.lag_s) == (rb.accepted, rb.reason, rb.lag_s)
            assert ra.d2 == rb.d2 or (math.isnan(ra.d2) and math.isnan(rb.d2))
            kinds.add((name, ra.accepted))
        ea, eb = fast.estimate(), slow.estimate()
        assert np.array_equal(ea.pose, eb.pose) and np.array_equal(ea.cov, eb.cov)
        assert (ea.t, ea.confidence, ea.lost) == (eb.t, eb.confidence, eb.lost)
        for name in ("x_prior", "P_prior", "x_post", "P_post", "_hv", "_hm"):
            assert np.array_equal(getattr(fast.ekf, name), getattr(slow.ekf, name)), name
        assert np.array_equal(fast.calibration.tilt, slow.calibration.tilt)
        assert fast.calibration.frames_used == slow.calibration.frames_used
        assert (fast._misses, fast.lost) == (slow._misses, slow.lost)
        for name in ("_rejected_innovations", "_rejected_covs"):  # what a miss remembers
            got, want = getattr(fast, name), getattr(slow, name)
            assert [y.tolist() for y in got] == [y.tolist() for y in want], name
        misses = max(misses, len(fast._rejected_innovations))
    assert {("lines", True), ("lines", False), ("goals", True)} <= kinds
    assert misses > 0
    if params.calibration.enabled:
        assert fast.calibration.frames_used > 100
        assert abs(fast.calibration.tilt[0]) > 0.001


def test_the_frame_kernel_equals_its_twin():
    """The one-call frame against the twins of its steps (within rounding), with and without
    the calibration, with and without a goal fix, and a fit on one line (pending)."""
    geo = FieldGeometry(load_field("msl2024"))
    rng = np.random.default_rng(94)
    lines = LocalizerParams().lines
    steps, max_steps, scale, kfl = _kernel_constants(lines)
    cam = SyntheticDetector(geo, np.random.default_rng(95))
    dmap = distance_map_for(geo.config)
    kinds = set()
    for trial in range(60):
        calibrating = trial % 3 != 0
        params = CALIBRATING if calibrating else LocalizerParams()
        ekf = _filter_with_history(rng)
        t_z = 0.5 + rng.uniform(0.0, 0.13)
        k = ekf.fix_row(t_z)
        x_k = ekf._hv[k, 1]
        truth = x_k + rng.normal(0, [0.05, 0.05, 0.02])
        if abs(truth[0]) > 9 or abs(truth[1]) > 6:
            continue
        pts = cam.detect(truth, t_z).line_points_rcs
        if trial % 10 == 5:  # one line only: the fit slides along it
            pts = np.column_stack([np.linspace(0.5, 3.0, 30), np.full(30, 1.2)])
        if len(pts) < 10:
            continue
        cal = MirrorCalibration(params.calibration)
        cal.tilt = np.radians([0.2, -0.1]) if trial % 2 else np.zeros(2)
        fixer = ff.FrameFixer(
            dmap, params.lines, cal, params.min_inliers, params.unobservable_std_m, 11.34, 0.15
        )
        goal = None
        if trial % 4 == 1:
            goal = (truth + rng.normal(0, 0.02, 3), np.diag([0.01, 0.01, 0.001]))
        hs0, hv0, hm0, hi = ekf._hs.copy(), ekf._hv.copy(), ekf._hm.copy(), ekf._hi
        got = fixer.fix(ekf, pts, t_z, k, goal, False)
        n_it = lines.iterations if min(len(pts), 100) >= lines.few_points else lines.iterations_few
        cp = params.calibration
        want = frame_fix_reference(
            pts,
            cal.tilt,
            cp.enabled,
            _SIGMA_REF,
            params.min_inliers,
            params.unobservable_std_m,
            goal,
            fixer.dmap.grid,
            fixer.dmap.x0,
            fixer.dmap.y0,
            fixer.dmap.resolution,
            dict(
                height_m=cp.camera_height_m,
                point_sigma_m=cp.point_sigma_m,
                max_residual_m=cp.max_residual_m,
                max_points=cp.max_points,
                min_points=cp.min_points,
                frame_tilt_std_rad=math.radians(cp.frame_tilt_std_deg),
            ),
            dict(
                max_points=lines.max_points,
                c=lines.c,
                steps0=steps,
                max_steps=max_steps,
                iters=n_it,
                h=_HESSIAN_STEPS,
                k=kfl,
                scale=scale,
                sys_var=lines.systematic_m**2,
            ),
            (hs0, hv0, hm0, hi),
            t_z,
            k,
            dict(
                gate_chi2=11.34, q_t=np.array(ekf.params.q_per_s), p_max=np.array(ekf.params.p_max)
            ),
        )
        assert np.array_equal(got.x_ref, want["x_ref"])
        np.testing.assert_allclose(got.pose, want["fit"][0], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got.cov, want["fit"][1], rtol=1e-6, atol=1e-12)
        assert got.inlier_fraction == want["fit"][3]
        assert (got.info is None) == (want["info"] is None)
        assert (got.lines, got.pending) == (want["lines"], want["pending"])
        if want["filter"] is None:
            assert len(got.status) == 0
        else:
            status, d2s, *states, changed, x, p, (hv, hm) = want["filter"]
            assert list(got.status) == status
            np.testing.assert_allclose(got.d2, d2s, rtol=1e-6)
            for g, w in zip((*got.prior, *got.post), states, strict=True):
                np.testing.assert_allclose(g, w, rtol=1e-6, atol=1e-9)
            assert (got.newest is not None) == changed
            if changed:
                np.testing.assert_allclose(got.newest[0], x, rtol=1e-6, atol=1e-9)
                np.testing.assert_allclose(got.newest[1], p, rtol=1e-6, atol=1e-12)
                np.testing.assert_allclose(ekf._hv, hv, rtol=1e-6, atol=1e-9)
                np.testing.assert_allclose(ekf._hm, hm, rtol=1e-6, atol=1e-12)
        kinds.add(
            ("pending" if got.pending else "lines" if got.lines else "no lines")
            + (" + goal" if goal is not None else "")
        )
    assert {"lines", "lines + goal"} <= kinds
    assert any(kind.startswith("pending") for kind in kinds)


def test_each_frames_fix_has_arrays_of_its_own():
    """The arrays of a FrameFix (views of one buffer per frame) keep their values when the
    next frame is fixed, and the filter's state taken from one frame is not moved by the
    next: two accepted frames in a row, the first's figures copied before the second."""
    geo = FieldGeometry(load_field("msl2024"))
    params = LocalizerParams()
    ekf = _filter_with_history(np.random.default_rng(7))
    ekf.reset(np.array([1.0, 0.5, 0.2]), np.diag([0.01, 0.01, 0.001]), 0.5)
    for j in range(1, 14):
        ekf.predict(0.5 + 0.01 * j, np.zeros(3), np.eye(3) * 1e-6)
    cal = MirrorCalibration(params.calibration)
    fixer = ff.FrameFixer(
        distance_map_for(geo.config),
        params.lines,
        cal,
        params.min_inliers,
        params.unobservable_std_m,
        11.34,
        0.15,
    )
    cam = SyntheticDetector(geo, np.random.default_rng(8))
    seen = []
    for t_z in (0.58, 0.6):
        k = ekf.fix_row(t_z)
        pts = cam.detect([1.02, 0.49, 0.21], t_z).line_points_rcs
        got = fixer.fix(ekf, pts, t_z, k, None, False)
        assert got.lines and not got.pending and got.status == (2,)
        ekf.commit(t_z, got.status, got.d2, got.prior, got.post, got.newest)
        seen.append((got, [np.array(a) for a in (got.x_ref, got.pose, got.cov, *got.newest)]))
    first, copies = seen[0]
    for a, c in zip((first.x_ref, first.pose, first.cov, *first.newest), copies, strict=True):
        assert np.array_equal(a, c)
    assert not np.shares_memory(first.pose, seen[1][0].pose)
    assert np.array_equal(ekf.x, seen[1][0].newest[0])
    assert not np.array_equal(copies[3], ekf.x)  # the second frame moved the estimate


def test_warm_up_compiles_the_frame_kernel_once():
    """The warm-up reaches the one-call frame in its one variant, read-only points included."""
    from omnisoccer.runtime.warm import warm_up_localizer

    geo = FieldGeometry(load_field("persia2003"))
    warm_up_localizer(geo, ROBOT, CALIBRATING)
    assert len(ff._frame_fix.signatures) == 1
    loc = Localizer(geo, ROBOT, np.random.default_rng(2), np.array([1.0, 0.5, 0.2]))
    pts = SyntheticDetector(geo, np.random.default_rng(1)).detect([1.0, 0.5, 0.2], 0.0)
    q = pts.line_points_rcs.copy()
    q.setflags(write=False)
    for k in range(1, 5):
        loc.on_sensor_frame(dataclasses.replace(_still_frame(), t=0.005 * k), now=0.005 * k)
    loc.on_detections(Detections(t=0.01, line_points_rcs=q), now=0.02)
    assert len(ff._frame_fix.signatures) == 1


def _still_frame():
    from omnisoccer.hal.frames import SensorFrame

    z = np.zeros(3, np.int64)
    return SensorFrame(0.0, 0, z, z, np.ones(3, bool), -1)

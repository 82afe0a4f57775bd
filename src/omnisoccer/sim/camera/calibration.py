"""The detection model's noise, measured on the real pipeline running on rendered frames.

:func:`measure_calibration` renders random scenes (with spectators and orange clutter, sensor
noise and blur), runs :class:`VisionPipeline` on them, scores it against truth
(:mod:`omnisoccer.sim.camera.evaluation`) and fits:

* ball: distance sigma per distance (m), bearing sigma (rad), miss rate per distance, the
  largest distance it is seen at, detection rate and relative distance sigma when partly
  hidden, false balls per frame inside and outside the field;
* goal posts: bearing sigma per distance (rad), miss rate; with one post hidden by a robot,
  how often the goal is still reported and the hidden post's bearing sigma (rad);
* robots: distance sigma per distance (m), bearing sigma (rad), miss rate, false ones per frame;
* line points: error sigma per range (m), range, and the share of visible line points found.

The result is data (:class:`~omnisoccer.vision.noise.NoiseCalibration`, JSON in
``vision/detection-calibration.json``); ``omnisoccer vision calibrate`` re-measures it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.sim.camera.evaluation import PipelineErrors, score_frame
from omnisoccer.sim.camera.render import OmniRenderer, RenderOptions
from omnisoccer.sim.camera.scene import Clutter, make_clutter, random_scene
from omnisoccer.sim.camera.training import default_colour_table
from omnisoccer.vision.mirror import load_camera
from omnisoccer.vision.noise import NoiseCalibration
from omnisoccer.vision.pipeline import VisionPipeline


def _binned_sigma(
    x: NDArray, err: NDArray, edges: NDArray, signed: bool = True
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Robust sigma (1.4826 MAD; for unsigned errors 1.4826 median) per bin of ``x``."""
    idx = np.digitize(x, edges) - 1
    xs, ys = [], []
    for k in range(len(edges) - 1):
        e = err[(idx == k) & np.isfinite(err)]
        if e.size >= 5:
            mad = np.median(np.abs(e - np.median(e))) if signed else np.median(np.abs(e))
            xs.append(float(np.mean(x[idx == k])))
            ys.append(float(1.4826 * mad))
    return (tuple(xs), tuple(ys)) if xs else ((1.0,), (0.01,))


def _binned_rate(
    x: NDArray, hit: NDArray, edges: NDArray
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    idx = np.digitize(x, edges) - 1
    xs, ys = [], []
    for k in range(len(edges) - 1):
        m = idx == k
        if m.sum() >= 5:
            xs.append(float(np.mean(x[m])))
            ys.append(float(np.mean(hit[m])))
    return (tuple(xs), tuple(ys)) if xs else ((1.0,), (0.0,))


def _robust_sigma(e: NDArray) -> float:
    e = e[np.isfinite(e)]
    return float(1.4826 * np.median(np.abs(e - np.median(e)))) if e.size else 0.01


EDGES = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0, 14.0])


def fit_calibration(
    errors: PipelineErrors, line_candidates: int, line_points_max: int, source: str = ""
) -> NoiseCalibration:
    """Fit a :class:`NoiseCalibration` to collected pipeline errors.

    Args:
        errors: errors of the pipeline on rendered frames.
        line_candidates: how many true line points the frames held within line range
            (visible ones), so ``line_keep`` = found / candidates.
        line_points_max: the pipeline's per-frame line point cap.
        source: a note on how it was measured.
    """
    a = errors.arrays()
    found = a["ball_found"].astype(bool)
    d_found = a["ball_dist"][found]
    ball_sd, ball_sm = _binned_sigma(d_found, a["ball_dist_err"][found], EDGES)
    miss_d, miss_p = _binned_rate(a["ball_dist"], (~found).astype(float), EDGES)
    be = a["ball_bearing_err"][found]
    occl = a["ball_occluded_found"]
    pf = a["post_found"].astype(bool)
    post_d, post_s = _binned_sigma(a["post_dist"][pf], a["post_err"][pf], EDGES)
    rf = a["robot_found"].astype(bool)
    rob_d, rob_s = _binned_sigma(a["robot_dist"][rf], a["robot_dist_err"], EDGES)
    rbe = a["robot_bearing_err"]
    line_d, line_s = _binned_sigma(
        a["line_range"], a["line_err"], np.arange(0.0, 6.01, 0.5), signed=False
    )
    n_lines = int(a["line_counts"].sum())
    return NoiseCalibration(
        ball_sigma_d=ball_sd,
        ball_sigma_m=ball_sm,
        ball_miss_d=miss_d,
        ball_miss_p=miss_p,
        ball_bearing_sigma=_robust_sigma(be),
        ball_range_max_m=float(np.percentile(d_found, 99)) if d_found.size else 0.0,
        ball_occluded_detect=float(occl.mean()) if occl.size else 0.0,
        ball_occluded_rel_sigma=_robust_sigma(a["ball_occluded_rel_err"]),
        ball_false_in_field=float(a["false_balls_in_field"].mean()),
        ball_false_outside=float(a["false_balls"].mean() - a["false_balls_in_field"].mean()),
        post_sigma_d=post_d,
        post_sigma_rad=post_s,
        post_miss=float((~pf).mean()) if pf.size else 0.0,
        post_occluded_report=float(np.mean(a["post_occluded_found"]))
        if a["post_occluded_found"].size
        else 0.0,
        post_occluded_sigma=_robust_sigma(a["post_occluded_err"]),
        robot_sigma_d=rob_d,
        robot_sigma_m=rob_s,
        robot_bearing_sigma=_robust_sigma(rbe),
        robot_miss=float((~rf).mean()) if rf.size else 0.0,
        robot_false=float(a["robot_false"].mean()),
        line_sigma_d=line_d,
        line_sigma_m=line_s,
        line_range_max_m=float(np.percentile(a["line_range"], 99)) if n_lines else 0.0,
        line_keep=float(min(1.0, n_lines / max(line_candidates, 1))),
        line_points_max=int(line_points_max),
        frames=int(errors.frames),
        source=source,
    )


def measure_calibration(
    rng: np.random.Generator,
    n_frames: int = 300,
    field: str = "persia2003",
    camera: str = "omni3",
    options: RenderOptions | None = None,
    clutter: tuple[Clutter, ...] | None = None,
) -> tuple[NoiseCalibration, PipelineErrors]:
    """Render ``n_frames`` random scenes, run the pipeline, fit the detection noise.

    Args:
        rng: random generator (scenes, clutter, image noise).
        n_frames: frames to render.
        field, camera: presets.
        options: image degradations (default: noise 3, blur 0.5 px).
        clutter: things outside the field (default: :func:`make_clutter` with seed 2003); the
            false-ball rate outside the field depends on this layout.

    Returns:
        The fitted calibration and the raw errors.
    """
    from omnisoccer.sim.camera.model import visible_line_points

    cfg = load_field(field)
    geometry = FieldGeometry(cfg)
    cam = load_camera(camera)
    if clutter is None:
        clutter = make_clutter(geometry, np.random.default_rng(2003))
    renderer = OmniRenderer(cam, geometry, clutter)
    pipeline = VisionPipeline(cam, default_colour_table(field, camera), cfg)
    opts = options or RenderOptions(noise_sigma=3.0, blur_sigma_px=0.5)
    errors = PipelineErrors()
    scenes = []
    for i in range(n_frames):
        scene = random_scene(
            geometry, rng, n_robots=int(rng.integers(2, 8)), ball_range=(0.5, 11.0)
        )
        frame = renderer.render(scene, opts, rng)
        score_frame(
            errors,
            pipeline.process(frame.image, t=float(i)),
            scene,
            geometry,
            cam.body_mask_distance,
        )
        scenes.append(scene)
    note = (
        f"{n_frames} frames, {field}/{camera}, "
        f"noise {opts.noise_sigma}, blur {opts.blur_sigma_px} px"
    )
    cal = fit_calibration(errors, 1, pipeline.params.max_line_points, note)
    # line_keep: found line points per visible true line point within the fitted range.
    candidates = sum(
        len(visible_line_points(s, geometry, cal.line_range_max_m, cam.body_mask_distance))
        for s in scenes
    )
    found = int(errors.arrays()["line_counts"].sum())
    return replace(cal, line_keep=float(min(1.0, found / max(candidates, 1)))), errors

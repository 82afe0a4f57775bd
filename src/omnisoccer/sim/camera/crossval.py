"""Cross-validation of the fast detection model against the vision pipeline, and its refit.

:func:`run_crossval` plays the same seeded scenes through both camera sources: rendered
(:class:`OmniRenderer`, the match's noise and blur, spectators of a few halls) and run through
the pipeline a robot runs (its default colour table and camera preset), and drawn by the
:class:`DetectionModel`. Both are scored against truth (:func:`score_frame`), and
:func:`curves` turns each source's errors into curves over distance per object class:

* ball: radial sigma and bearing sigma (robust, 1.4826 MAD), miss rate, false balls per
  frame by their reported distance, and per frame inside the field;
* goal posts: bearing sigma and miss rate (goals with both posts in sight);
* obstacles (robots): radial and bearing sigma, miss rate, false ones per frame in the field;
* line points: points per frame and their error sigma (1.4826 median distance to the paint)
  by range, the share of the visible true line points (``LINE_CANDIDATE_SPACING_M`` apart)
  found, the share further than
  :data:`FALSE_LINE_M` from any paint.

:func:`agreement` compares the two at :data:`REPORT_DISTANCES_M` for the ball (distance sigma,
miss rate, false-ball rate): the ratio model / pipeline, called agreeing within
:data:`AGREEMENT` only where the sample supports a 30 % statement (see :func:`agreement`).
With ``refit``, the model is first refitted from the pipeline's run
(:func:`~omnisoccer.sim.camera.calibration.fit_calibration`) and then played on the same scenes:
``omnisoccer vision crossval --write`` writes that calibration, which is how the shipped
``vision/detection-calibration.json`` is made.

Scenes (:func:`crossval_scenes`): 2-7 other robots and the camera robot anywhere on the field,
the ball at a distance drawn uniformly over 0.5-6 m (four in five) or 6-13 m, at a uniform
bearing, on the field and clear of the robots. Every draw comes from one seed, so a run repeats
to the bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.sim.camera.calibration import (
    BALL_EDGES,
    EDGES,
    FALSE_EDGES,
    LINE_EDGES,
    fit_calibration,
)
from omnisoccer.sim.camera.evaluation import PipelineErrors, score_frame
from omnisoccer.sim.camera.model import DetectionModel, visible_line_points
from omnisoccer.sim.camera.render import OmniRenderer, RenderOptions
from omnisoccer.sim.camera.scene import Scene, make_clutter, random_scene
from omnisoccer.vision.colour import ColourTable
from omnisoccer.vision.mirror import load_camera
from omnisoccer.vision.noise import LINE_CANDIDATE_SPACING_M, NoiseCalibration
from omnisoccer.vision.pipeline import VisionPipeline

DEFAULT_FRAMES = 4000
#: The colour table a robot runs when its configuration names none (``agent.vision``'s
#: default, package data); read here without importing the agent, whose world model loads
#: the shipped calibration this module may be rewriting.
ROBOT_COLOURS = "colours-omni3.npz"
#: Distances (m) at which the ball's model and pipeline figures are compared.
REPORT_DISTANCES_M = (1.0, 3.0, 5.0)
#: The agreement asked of the model: within this share of the pipeline's figure.
AGREEMENT = 0.3
#: Halls (spectator layouts) the frames are shared out over, one after the other.
HALLS = 4
#: A line point further than this (m) from any paint counts as false.
FALSE_LINE_M = 0.15
#: Fewest samples per source for a sigma ratio to be judged: the ratio of two robust sigmas of
#: n samples each has a relative standard error of about 1.65 / sqrt(n), 15 % at n = 120.
MIN_SIGMA_SAMPLES = 120
#: Largest relative standard error of a rate ratio, sqrt(1/k_model + 1/k_pipeline) for event
#: counts k, for it to be judged (so that 30 % is two standard errors).
MAX_RATE_RATIO_SE = 0.15


ProgressFn = Callable[[int, int], None]


def crossval_scenes(
    geometry: FieldGeometry,
    rng: np.random.Generator,
    n: int,
    ball_distances: Sequence[float] | None = None,
) -> list[Scene]:
    """``n`` scenes (see the module docstring); with ``ball_distances`` (m), the ball at one of
    them (drawn uniformly), +-0.25 m.
    """
    hx, hy = geometry.half_length - 0.3, geometry.half_width - 0.3
    scenes = []
    for i in range(n):
        s = random_scene(geometry, rng, n_robots=int(rng.integers(2, 8)), ball_range=(0.5, 6.0))
        cam, r = s.camera_pose[:2], s.ball_radius
        others = s.robots[:, :2]
        for _ in range(20):
            if ball_distances is not None:
                d = float(rng.choice(ball_distances)) + rng.uniform(-0.25, 0.25)
            elif rng.random() < 0.8:
                d = rng.uniform(0.5, 6.0)
            else:
                d = rng.uniform(6.0, 13.0)
            a = rng.uniform(-np.pi, np.pi, 50)
            p = cam + d * np.stack([np.cos(a), np.sin(a)], 1)
            ok = (np.abs(p[:, 0]) <= hx) & (np.abs(p[:, 1]) <= hy)
            if len(others):
                gap = np.linalg.norm(p[:, None] - others[None], axis=-1).min(axis=1)
                ok &= gap > s.robot_radius.max() + r + 0.02
            if ok.any():
                ball = np.array([*p[np.flatnonzero(ok)[0]], r])
                s = Scene(
                    s.camera_pose,
                    ball,
                    s.robots,
                    s.robot_teams,
                    s.robot_radius,
                    s.robot_height,
                    r,
                    float(i),
                )
                break
        scenes.append(s)
    return scenes


@dataclass
class CrossvalResult:
    """Both sources' errors on the same scenes, and the calibration the model ran with.

    Attributes:
        seed: the run's seed.
        scenes: the scenes, in order.
        pipeline, model: each source's errors (:class:`PipelineErrors`).
        line_candidates: (len(LINE_EDGES) - 1,) visible true line points over the frames per
            range bin (the denominators of the found shares).
        calibration: the model's calibration (refitted from ``pipeline`` with ``refit``).
        refitted: whether it was refitted.
    """

    seed: int
    scenes: list[Scene]
    pipeline: PipelineErrors
    model: PipelineErrors
    line_candidates: NDArray[np.float64]
    calibration: NoiseCalibration
    refitted: bool = False
    setup: dict = field(default_factory=dict)


def run_crossval(
    seed: int = 1,
    frames: int = DEFAULT_FRAMES,
    field_preset: str = "persia2003",
    camera: str = "omni3",
    calibration: NoiseCalibration | None = None,
    refit: bool = False,
    options: RenderOptions | None = None,
    ball_distances: Sequence[float] | None = None,
    progress: ProgressFn | None = None,
) -> CrossvalResult:
    """Play ``frames`` seeded scenes through the pipeline and the model (module docstring).

    Args:
        seed: seeds the scenes, the halls, the image noise and the model's draws (apart).
        frames: scenes to play.
        field_preset, camera: presets.
        calibration: the model's calibration (default: the shipped one); ignored with refit.
        refit: fit the model's calibration from this run's pipeline errors first.
        options: image degradations (default: the match's, noise 3 and blur 0.5 px).
        ball_distances: put the ball only near these distances (m) (:func:`crossval_scenes`).
        progress: called with (frames done, frames in all) as the pipeline runs.
    """
    cfg = load_field(field_preset)
    geometry = FieldGeometry(cfg)
    cam = load_camera(camera)
    with resources.as_file(resources.files("omnisoccer.vision").joinpath(ROBOT_COLOURS)) as path:
        pipeline = VisionPipeline(cam, ColourTable.load(path), cfg)
    s_scene, s_hall, s_image, s_model = np.random.SeedSequence(seed).spawn(4)
    scenes = crossval_scenes(geometry, np.random.default_rng(s_scene), frames, ball_distances)
    hall_rng, image_rng = np.random.default_rng(s_hall), np.random.default_rng(s_image)
    opts = options or RenderOptions(noise_sigma=3.0, blur_sigma_px=0.5)
    per_hall = max(1, math.ceil(frames / HALLS))
    e_pipe = PipelineErrors()
    renderer = None
    for i, scene in enumerate(scenes):
        if i % per_hall == 0:
            renderer = OmniRenderer(cam, geometry, make_clutter(geometry, hall_rng))
        image = renderer.render(scene, opts, image_rng).image
        score_frame(
            e_pipe, pipeline.process(image, t=scene.t), scene, geometry, cam.body_mask_distance
        )
        if progress is not None:
            progress(i + 1, frames)
    if refit:
        note = (
            f"vision crossval, seed {seed}, {frames} frames, {HALLS} halls, "
            f"{field_preset}/{camera}, noise {opts.noise_sigma}, blur {opts.blur_sigma_px} px"
        )
        calibration = fit_calibration(
            e_pipe,
            scenes,
            geometry,
            pipeline.params.max_line_points,
            cam.body_mask_distance,
            note,
        )
    model = DetectionModel(geometry, calibration, cam.body_mask_distance)
    model_rng = np.random.default_rng(s_model)
    e_model = PipelineErrors()
    candidates = np.zeros(len(LINE_EDGES) - 1)
    for scene in scenes:
        score_frame(
            e_model, model.detect(scene, model_rng), scene, geometry, cam.body_mask_distance
        )
        pts = visible_line_points(
            scene, geometry, LINE_EDGES[-1], cam.body_mask_distance, LINE_CANDIDATE_SPACING_M
        )
        candidates += np.histogram(np.hypot(pts[:, 0], pts[:, 1]), LINE_EDGES)[0]
    setup = {
        "frames": frames,
        "field": field_preset,
        "camera": camera,
        "noise": opts.noise_sigma,
        "blur_px": opts.blur_sigma_px,
        "halls": HALLS,
    }
    return CrossvalResult(seed, scenes, e_pipe, e_model, candidates, model.cal, refit, setup)


# ---------------------------------------------------------------- curves


def _robust(e: NDArray, signed: bool = True) -> float:
    """1.4826 MAD (unsigned: 1.4826 median of |e|); NaN without samples."""
    e = e[np.isfinite(e)]
    if not e.size:
        return math.nan
    return float(1.4826 * np.median(np.abs(e - np.median(e)) if signed else np.abs(e)))


@dataclass(frozen=True)
class Curve:
    """One quantity of one source over distance bins.

    Attributes:
        edges: (m + 1,) bin edges (m).
        value: (m,) the quantity per bin (NaN where the bin is empty).
        n: (m,) samples behind each value (sightings for sigmas and miss rates; events for
            per-frame rates).
    """

    edges: NDArray[np.float64]
    value: NDArray[np.float64]
    n: NDArray[np.int_]

    def at(self, d: float) -> tuple[float, int]:
        """The value and its sample count in the bin holding ``d`` (m)."""
        k = int(np.clip(np.searchsorted(self.edges, d, side="right") - 1, 0, len(self.value) - 1))
        return float(self.value[k]), int(self.n[k])


def _binned(x: NDArray, y: NDArray, edges: NDArray, fn: Callable[[NDArray], float]) -> Curve:
    idx = np.digitize(x, edges) - 1
    vals, ns = [], []
    for k in range(len(edges) - 1):
        sel = y[(idx == k) & np.isfinite(y)]
        ns.append(sel.size)
        vals.append(fn(sel) if sel.size else math.nan)
    return Curve(np.asarray(edges, float), np.array(vals), np.array(ns))


def _per_frame(x: NDArray, frames: int, edges: NDArray) -> Curve:
    n = np.histogram(x, edges)[0]
    return Curve(np.asarray(edges, float), n / max(frames, 1), n)


def curves(errors: PipelineErrors, line_candidates: NDArray) -> dict[str, Curve]:
    """Every curve of one source (names ``class.quantity``; see the module docstring)."""
    a = errors.arrays()
    frames = errors.frames
    bf = a["ball_found"].astype(bool)
    pf = a["post_found"].astype(bool)
    rf = a["robot_found"].astype(bool)
    fo = a["false_ball_outside"].astype(bool)
    fd = a["false_ball_dist"]
    lines_per_frame = _per_frame(a["line_range"], frames, LINE_EDGES)
    found = lines_per_frame.n / np.maximum(line_candidates, 1)
    err = a["line_err"]
    far = np.where(err > FALSE_LINE_M, 1.0, 0.0)
    return {
        "ball.radial_sigma_m": _binned(
            a["ball_dist"][bf], a["ball_dist_err"][bf], BALL_EDGES, _robust
        ),
        "ball.bearing_sigma_rad": _binned(
            a["ball_dist"][bf], a["ball_bearing_err"][bf], BALL_EDGES, _robust
        ),
        "ball.miss_rate": _binned(a["ball_dist"], (~bf).astype(float), BALL_EDGES, np.mean),
        "ball.false_per_frame": _per_frame(fd, frames, FALSE_EDGES),
        "ball.false_in_field_per_frame": _per_frame(fd[~fo], frames, FALSE_EDGES),
        "posts.bearing_sigma_rad": _binned(a["post_dist"][pf], a["post_err"][pf], EDGES, _robust),
        "posts.miss_rate": _binned(a["post_dist"], (~pf).astype(float), EDGES, np.mean),
        "obstacles.radial_sigma_m": _binned(
            a["robot_dist"][rf], a["robot_dist_err"], EDGES, _robust
        ),
        "obstacles.bearing_sigma_rad": _binned(
            a["robot_dist"][rf], a["robot_bearing_err"], EDGES, _robust
        ),
        "obstacles.miss_rate": _binned(a["robot_dist"], (~rf).astype(float), EDGES, np.mean),
        "lines.points_per_frame": lines_per_frame,
        "lines.found_share": Curve(LINE_EDGES, found, lines_per_frame.n),
        "lines.sigma_m": _binned(
            a["line_range"], err, LINE_EDGES, lambda e: _robust(e, signed=False)
        ),
        "lines.false_share": _binned(a["line_range"], far, LINE_EDGES, np.mean),
    }


def totals(errors: PipelineErrors) -> dict[str, float]:
    """Per-frame figures of one source: false balls (all, in the field), false obstacles in
    the field, line points, the share of robots a nearer one partly hides that are still
    reported; and the ball's and posts' overall miss rates."""
    a = errors.arrays()
    return {
        "false_balls_per_frame": float(a["false_balls"].mean()),
        "false_balls_in_field_per_frame": float(a["false_balls_in_field"].mean()),
        "false_obstacles_per_frame": float(a["robot_false"].mean()),
        "line_points_per_frame": float(a["line_counts"].mean()),
        "obstacle_occluded_found": float(np.mean(a["robot_occluded_found"]))
        if a["robot_occluded_found"].size
        else 0.0,
        "ball_miss_rate": float(1.0 - a["ball_found"].mean()) if a["ball_found"].size else 0.0,
        "post_miss_rate": float(1.0 - a["post_found"].mean()) if a["post_found"].size else 0.0,
    }


# ---------------------------------------------------------------- agreement


@dataclass(frozen=True)
class Agreement:
    """The model against the pipeline for one quantity at one distance.

    Attributes:
        quantity: curve name (``ball.radial_sigma_m`` ...).
        distance_m: where (m; the bin holding it).
        pipeline, model: the two values.
        n_pipeline, n_model: samples (sigmas) or events (rates) behind them.
        ratio: model / pipeline (NaN when the pipeline's is 0).
        verdict: ``"agree"`` (within :data:`AGREEMENT`), ``"differ"``, or, where the sample
            cannot carry a 30 % statement, ``"consistent"`` / ``"inconsistent"`` (the two
            within two standard errors of each other, or not; two rates of zero are
            consistent), or ``"no sample"`` (a sigma with no sightings).
    """

    quantity: str
    distance_m: float
    pipeline: float
    model: float
    n_pipeline: int
    n_model: int
    ratio: float
    verdict: str

    @property
    def supported(self) -> bool:
        """Whether the sample carries a within-30 % statement."""
        return self.verdict in ("agree", "differ")


def _compare(
    quantity: str, d: float, p: Curve, m: Curve, is_rate: bool, frames: tuple[int, int]
) -> Agreement:
    vp, kp = p.at(d)
    vm, km = m.at(d)
    ratio = vm / vp if vp > 0 else math.nan
    within = math.isfinite(ratio) and abs(ratio - 1.0) <= AGREEMENT
    if not is_rate:
        if min(kp, km) >= MIN_SIGMA_SAMPLES:
            verdict = "agree" if within else "differ"
        elif math.isfinite(ratio):
            se = 1.65 / math.sqrt(min(kp, km))
            verdict = "consistent" if abs(ratio - 1.0) <= 2 * se else "inconsistent"
        else:
            verdict = "no sample"
        return Agreement(quantity, d, vp, vm, kp, km, ratio, verdict)
    # Rates: events kp of np_ trials (or frames), km of nm.
    if kp > 0 and km > 0 and math.sqrt(1 / kp + 1 / km) <= MAX_RATE_RATIO_SE:
        verdict = "agree" if within else "differ"
    else:
        np_, nm = frames
        sp = math.sqrt(kp + 1) / max(np_, 1)
        sm = math.sqrt(km + 1) / max(nm, 1)
        diff = abs(kp / max(np_, 1) - km / max(nm, 1))
        verdict = "consistent" if diff <= 2 * math.hypot(sp, sm) else "inconsistent"
    return Agreement(quantity, d, vp, vm, kp, km, ratio, verdict)


def _events(rate: Curve) -> NDArray[np.int_]:
    """Event counts behind a rate curve of sightings (0 in empty bins)."""
    return np.round(np.nan_to_num(rate.value) * rate.n).astype(int)


def agreement(
    result: CrossvalResult, distances: Sequence[float] = REPORT_DISTANCES_M
) -> list[Agreement]:
    """The ball's distance sigma, miss rate and false-ball rate, model against pipeline, at
    ``distances`` (m).

    A sigma ratio is judged when both sources have at least :data:`MIN_SIGMA_SAMPLES`
    sightings in the bin; a rate ratio when its relative standard error (Poisson on the event
    counts) is at most :data:`MAX_RATE_RATIO_SE`. Otherwise the verdict says only whether the
    two are consistent within two standard errors (a miss rate of 0 in both is).
    """
    cp = curves(result.pipeline, result.line_candidates)
    cm = curves(result.model, result.line_candidates)
    out = []
    fp, fm = result.pipeline.frames, result.model.frames
    for d in distances:
        miss_p, miss_m = cp["ball.miss_rate"], cm["ball.miss_rate"]
        n_seen = (miss_p.at(d)[1], miss_m.at(d)[1])
        out.append(
            _compare(
                "ball.radial_sigma_m",
                d,
                cp["ball.radial_sigma_m"],
                cm["ball.radial_sigma_m"],
                False,
                (0, 0),
            )
        )
        # Miss rates as event counts: misses of the sightings in the bin.
        mp = Curve(miss_p.edges, miss_p.value, _events(miss_p))
        mm = Curve(miss_m.edges, miss_m.value, _events(miss_m))
        out.append(_compare("ball.miss_rate", d, mp, mm, True, n_seen))
        out.append(
            _compare(
                "ball.false_per_frame",
                d,
                cp["ball.false_per_frame"],
                cm["ball.false_per_frame"],
                True,
                (fp, fm),
            )
        )
    return out


# ---------------------------------------------------------------- output

_UNITS = {"_m": ("mm", 1e3), "_rad": ("mrad", 1e3)}


def _scaled(name: str) -> tuple[str, float]:
    for suffix, (unit, k) in _UNITS.items():
        if name.endswith(suffix):
            return unit, k
    return "", 1.0


def format_table(result: CrossvalResult) -> str:
    """The report: per class and quantity, pipeline | model per distance bin, then totals and
    the agreement at :data:`REPORT_DISTANCES_M`."""
    cp = curves(result.pipeline, result.line_candidates)
    cm = curves(result.model, result.line_candidates)
    s = result.setup
    lines = [
        f"crossval: {s['frames']} frames, seed {result.seed}, {s['field']}/{s['camera']}, "
        f"noise {s['noise']}, blur {s['blur_px']} px, {s['halls']} halls; model calibration: "
        + ("refitted from this run" if result.refitted else result.calibration.source),
        "each cell: pipeline | model (n = sightings, or events for per-frame rates)",
    ]
    for name in cp:
        p, m = cp[name], cm[name]
        unit, k = _scaled(name)
        lines.append(f"\n{name}" + (f" [{unit}]" if unit else ""))
        for j in range(len(p.value)):
            if p.n[j] == 0 and m.n[j] == 0:
                continue
            lo, hi = p.edges[j], p.edges[j + 1]
            lines.append(
                f"  {lo:5.2f}-{hi:5.2f} m  {k * p.value[j]:10.4g} | {k * m.value[j]:<10.4g}"
                f"  n {p.n[j]:5d} | {m.n[j]:<5d}"
            )
    tp, tm = totals(result.pipeline), totals(result.model)
    lines.append("\nper frame / overall: pipeline | model")
    for key in tp:
        lines.append(f"  {key:34s} {tp[key]:10.4g} | {tm[key]:<10.4g}")
    lines.append(
        f"\nagreement at {', '.join(f'{d:g}' for d in REPORT_DISTANCES_M)} m "
        f"(model / pipeline, within {AGREEMENT:.0%}):"
    )
    for a in agreement(result):
        unit, k = _scaled(a.quantity)
        lines.append(
            f"  {a.quantity:22s} {a.distance_m:3.0f} m  pipeline {k * a.pipeline:9.4g} "
            f"model {k * a.model:9.4g} {unit:4s} n {a.n_pipeline:5d} | {a.n_model:<5d} "
            f"ratio {a.ratio:6.3f}  {a.verdict}"
        )
    return "\n".join(lines)


def plot(result: CrossvalResult, path: str) -> None:
    """The curves of both sources as a PNG grid (one panel per curve)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cp = curves(result.pipeline, result.line_candidates)
    cm = curves(result.model, result.line_candidates)
    names = list(cp)
    cols = 4
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        unit, k = _scaled(name)
        for c, label, style in ((cp[name], "pipeline", "o-"), (cm[name], "model", "s--")):
            centres = 0.5 * (c.edges[:-1] + c.edges[1:])
            ax.plot(centres, k * c.value, style, ms=3, label=label)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("distance (m)", fontsize=8)
        ax.set_ylabel(unit or "", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(names) :]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)

"""The station's ball fusion under a real camera's noise: each sighting's own covariance.

Four robots see a rolling, kicked ball (``synthetic.make_scene``) through CAMBADA's published
ball law (radial sigma ``0.01 d^2 - 0.01 d + 0.039`` m), a 1 deg bearing sigma, misses rising
from 5% to 10% with distance and 2% wild sightings (anywhere on the field), with slowly
drifting pose errors. The robots build their observations with the real code
(``observation_from_detections``) and their sensor model, CAMBADA's law: each sighting
carries its covariance, which the station fuses with. Scored as the match scores it: the
fused ball against the best robot's own filtered ball (``LocalWorldModel.own_ball``), median
error paired by cycle.

The same sightings with the robots believing the shipped (ideal-camera) calibration and the
station fusing isotropically are the station as it was when it took its noise from that file:
its gate refuses most true sightings and its ball is worse than the best robot's.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from omnisoccer.hal.detections import BallDetection, Detections
from omnisoccer.net.messages import Observation
from omnisoccer.worldmodel import (
    FusionParams,
    LocalWorldModel,
    SensorModel,
    StationFusion,
    cambada_sigma,
    observation_from_detections,
)
from tests.worldmodel.synthetic import HX, HY, make_scene

CAMBADA = (0.01, -0.01, 0.039)  # radial sigma a d^2 + b d + c (np.polyval order; m)
BEARING_SIGMA = math.radians(1.0)
WILD = 0.02  # share of sightings placed anywhere on the field
POSE_SIGMA, HEADING_SIGMA = 0.02, 0.005  # true pose error (m, rad), drifting
POSE_TAU = 0.5  # its correlation time (s)
REPORTED = 3.0  # the localizer reports this many times its true sigma (a conservative one)
WARMUP = 30  # cycles (1 s)


def _miss(d: float) -> float:
    """Probability of missing a visible ball at ``d`` (m): 5% near, 10% from 8 m."""
    return 0.05 + 0.05 * min(d / 8.0, 1.0)


def _frames(seed: int, seconds: float):
    """The scene and, per cycle, each robot's detections, its pose estimate and whether its
    sighting is wild: [(t, [(robot, Detections, pose_est, wild), ...]), ...]."""
    rng = np.random.default_rng(seed)
    scene = make_scene(rng, seconds)
    n = scene.mates.shape[1]
    err = np.zeros((n, 3))
    phi = math.exp(-1.0 / 30.0 / POSE_TAU)
    sig = np.array([POSE_SIGMA, POSE_SIGMA, HEADING_SIGMA])
    cycles = []
    for i, t in enumerate(scene.t.tolist()):
        err = phi * err + math.sqrt(1 - phi * phi) * rng.normal(0, sig, (n, 3))
        frame = []
        for r in range(n):
            pose = scene.mates[i, r]
            est = pose + err[r]
            rel = scene.ball[i] - pose[:2]
            d = float(np.hypot(*rel))
            balls: tuple[BallDetection, ...] = ()
            wild = False
            if rng.random() < WILD:  # anywhere on the field, as seen from the estimated pose
                p = rng.uniform([-HX, -HY], [HX, HY]) - est[:2]
                b = math.atan2(p[1], p[0]) - est[2]
                balls, wild = (BallDetection(b, float(np.hypot(*p))),), True
            elif rng.random() >= _miss(d):
                dist = max(d + rng.normal(0, float(cambada_sigma(d))), 0.05)
                b = math.atan2(rel[1], rel[0]) - pose[2] + rng.normal(0, BEARING_SIGMA)
                balls = (BallDetection(b, dist),)
            frame.append((r, Detections(t=t, balls=balls), est, wild))
        cycles.append((t, frame))
    return scene, cycles


def _observation(r: int, det: Detections, est: np.ndarray, sensor: SensorModel) -> Observation:
    cov = np.diag((REPORTED * np.array([POSE_SIGMA, POSE_SIGMA, HEADING_SIGMA])) ** 2)
    return observation_from_detections(r, 0, det, est, cov, 0.9, sensor=sensor)


def _run(seed: int, sensor: SensorModel, params: FusionParams, seconds: float = 20.0) -> dict:
    """Fused and single-robot errors per cycle, and the gate's verdicts on true and wild
    sightings."""
    scene, cycles = _frames(seed, seconds)
    station = StationFusion(0, params)
    locals_ = [LocalWorldModel(r, 0) for r in range(scene.mates.shape[1])]
    wild_at: set[tuple[int, float]] = set()
    verdicts: dict[bool, list[bool]] = {True: [], False: []}  # wild? -> accepted?
    update: Callable[..., bool] = station.ball.update

    def judged(t: float, z, sigma, robot, *args) -> bool:
        ok = update(t, z, sigma, robot, *args)
        verdicts[(robot, t) in wild_at].append(ok)
        return ok

    station.ball.update = judged  # type: ignore[method-assign]
    fused, single = [], [[] for _ in locals_]  # single[r]: (cycle, error)
    for i, (t, frame) in enumerate(cycles):
        for r, det, est, wild in frame:
            obs = _observation(r, det, est, sensor)
            if wild:
                wild_at.add((r, t))
            station.add(obs)
            locals_[r].observe(obs)
        w = station.step(t)
        truth = scene.ball[i]
        fused.append(float(np.hypot(*(w.ball_pos_fcs - truth))))
        if i < WARMUP:
            continue
        for r, loc in enumerate(locals_):
            own = loc.own_ball(t)
            if own is not None:
                single[r].append((i, float(np.hypot(*(np.asarray(own) - truth)))))
    n = len(verdicts[True]) + len(verdicts[False])
    assert station.ball_accepted + station.ball_gated == n
    assert station.ball_accepted == sum(verdicts[True]) + sum(verdicts[False])
    return {"fused": np.array(fused), "single": single, "verdicts": verdicts}


def _scores(run: dict, reference: dict | None = None) -> dict[str, float]:
    """Median fused error and the best robot's (lowest median of its own ball) on the cycles
    that robot had a ball (paired by cycle), their ratio, and the gate's acceptance shares."""
    ref = run if reference is None else reference
    seen = [s for s in ref["single"] if len(s) > 100]
    best = min(seen, key=lambda s: np.median([e for _, e in s]))
    cycles = [i for i, _ in best]
    single = float(np.median([e for _, e in best]))
    fused = float(np.median(run["fused"][cycles]))
    v = run["verdicts"]
    return {
        "fused_m": fused,
        "best_single_m": single,
        "ratio": fused / single,
        "true_kept": float(np.mean(v[False])),
        "wild_kept": float(np.mean(v[True])) if v[True] else 0.0,
        "p95_m": float(np.percentile(run["fused"][WARMUP:], 95)),
    }


LAW = SensorModel.from_law(CAMBADA, BEARING_SIGMA)


@pytest.mark.parametrize("seed", [1, 2], ids=["seed1", "seed2"])
def test_fused_ball_beats_the_best_robot_under_realistic_noise(seed):
    """With its sightings' own covariance the station's ball is at most 0.8x the best
    robot's own (median, paired by cycle), its gate keeps most true sightings and most wild
    ones out; with the ideal camera's noise model it was the other way round."""
    params = FusionParams.for_field(HX, HY, 4)
    new = _run(seed, LAW, params)
    got = _scores(new)
    assert got["ratio"] <= 0.8, got
    assert got["true_kept"] >= 0.9, got
    assert got["wild_kept"] <= 0.35, got
    assert got["p95_m"] < 0.4, got  # metres: no lost track
    # the station as it was: the shipped ideal-camera noise, isotropic
    iso = FusionParams.for_field(HX, HY, 4, isotropic_sightings=True)
    old = _scores(_run(seed, SensorModel.shipped(), iso), reference=new)
    assert old["ratio"] > 1.0 and old["true_kept"] < 0.5, old

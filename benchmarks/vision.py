"""Benchmark of omni-vision: rendering a 640 x 480 frame, the pipeline on it, the fast model.

Run: ``.venv/bin/python benchmarks/vision.py [--quick]``; the last line is one JSON object.
Times in ms per frame over random scenes (4 v 4 style: 2-7 other robots, a ball, 24 spectators
and 3 orange balls outside, sensor noise 3, blur 0.5 px), single thread. ``*_ms_*`` are wall
times (noisy on a shared machine), ``*_cpu_ms_median`` this thread's CPU time per call.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.sim.camera.model import DetectionModel
from omnisoccer.sim.camera.render import OmniRenderer, RenderOptions
from omnisoccer.sim.camera.scene import make_clutter, random_scene
from omnisoccer.sim.camera.training import default_colour_table
from omnisoccer.vision.mirror import load_camera
from omnisoccer.vision.pipeline import VisionPipeline


def _timed(fn, items):
    wall, cpu, out = [], [], []
    for it in items:
        t0, c0 = time.perf_counter(), time.thread_time()
        out.append(fn(it))
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - t0)
    return np.asarray(wall) * 1e3, np.asarray(cpu) * 1e3, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="30 frames instead of 300")
    ap.add_argument("--preset", default="persia2003")
    args = ap.parse_args()
    n = 30 if args.quick else 300
    rng = np.random.default_rng(2003)
    cfg = load_field(args.preset)
    geometry = FieldGeometry(cfg)
    cam = load_camera("omni3")
    t0 = time.perf_counter()
    renderer = OmniRenderer(cam, geometry, make_clutter(geometry, rng))
    pipeline = VisionPipeline(cam, default_colour_table(args.preset), cfg)
    model = DetectionModel(geometry)
    setup_s = time.perf_counter() - t0
    scenes = [random_scene(geometry, rng, n_robots=int(rng.integers(2, 8))) for _ in range(n)]
    opts = RenderOptions(noise_sigma=3.0, blur_sigma_px=0.5)
    renderer.render(scenes[0], opts, rng)  # warm-up
    r_wall, r_cpu, frames = _timed(lambda s: renderer.render(s, opts, rng).image, scenes)
    c_wall, _, _ = _timed(lambda s: renderer.render(s), scenes)
    pipeline.process(frames[0])
    p_wall, p_cpu, dets = _timed(pipeline.process, frames)
    m_wall, _, _ = _timed(lambda s: model.detect(s, rng), scenes)
    result = {
        "frames": n,
        "image": f"{cam.width}x{cam.height}",
        "pipeline_ms_median": round(float(np.median(p_wall)), 3),
        "pipeline_ms_p99": round(float(np.percentile(p_wall, 99)), 3),
        "pipeline_cpu_ms_median": round(float(np.median(p_cpu)), 3),
        "pipeline_ms_min": round(float(p_wall.min()), 3),
        "render_ms_median": round(float(np.median(r_wall)), 3),
        "render_ms_p99": round(float(np.percentile(r_wall, 99)), 3),
        "render_cpu_ms_median": round(float(np.median(r_cpu)), 3),
        "render_clean_ms_median": round(float(np.median(c_wall)), 3),
        "model_ms_median": round(float(np.median(m_wall)), 3),
        "model_ms_p99": round(float(np.percentile(m_wall, 99)), 3),
        "setup_s": round(setup_s, 2),
        "balls_per_frame": round(float(np.mean([len(d.balls) for d in dets])), 2),
        "line_points_per_frame": round(float(np.mean([len(d.line_points_rcs) for d in dets])), 1),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()

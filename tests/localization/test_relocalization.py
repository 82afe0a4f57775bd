"""Global relocalization: hypotheses, restarts, and the 180-degree symmetry."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.localization import distance_map_for, global_hypotheses, mirror_pose
from omnisoccer.localization.line_matching import batch_errors
from omnisoccer.sim.camera.synthetic import SyntheticDetector

GEO = FieldGeometry(load_field("msl2024"))
DMAP = distance_map_for(GEO.config)


@pytest.mark.parametrize("pose", [(3.0, 1.5, 0.7), (-6.0, -4.0, 2.5), (0.5, 5.0, -1.0)])
def test_finds_the_pose_anywhere_with_a_heading_hint(pose):
    pose = np.array(pose)
    pts = SyntheticDetector(GEO, np.random.default_rng(0)).detect(pose, 0.0).line_points_rcs
    hyps = global_hypotheses(pts, GEO, DMAP, np.random.default_rng(1), heading_hint=pose[2] + 0.2)
    best = hyps[0].pose
    assert np.hypot(*(best[:2] - pose[:2])) < 0.1
    assert abs(wrap_pi(best[2] - pose[2])) < np.radians(2)


def test_the_field_is_point_symmetric_and_the_hint_picks_the_right_mirror():
    pose = np.array([3.0, 1.5, 0.7])
    pts = SyntheticDetector(GEO, np.random.default_rng(2)).detect(pose, 0.0).line_points_rcs
    both = np.array([pose, mirror_pose(pose)])
    e = batch_errors(
        DMAP.grid, DMAP.x0, DMAP.y0, 1 / DMAP.resolution, pts, np.ones(len(pts)), both, 0.25**2
    )
    assert abs(e[0] - e[1]) < 0.02  # lines alone cannot tell them apart
    free = global_hypotheses(pts, GEO, DMAP, np.random.default_rng(3))
    top2 = [h.pose for h in free[:2]]
    assert any(np.hypot(*(h[:2] - pose[:2])) < 0.1 for h in top2)
    assert any(np.hypot(*(h[:2] + pose[:2])) < 0.1 for h in top2)
    hinted = global_hypotheses(pts, GEO, DMAP, np.random.default_rng(3), heading_hint=0.6)
    assert all(abs(wrap_pi(h.pose[2] - 0.6)) < 0.6 for h in hinted)

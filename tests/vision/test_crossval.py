"""Cross-validation of the detection model against the pipeline (``omnisoccer vision crossval``).

The agreement test plays 450 seeded scenes with the ball within 0.25 m of 1, 3 or 5 m through
the renderer + pipeline and through the model with the shipped calibration. Sample (seed 7):
151, 141 and 122 unhidden ball sightings per source at 1, 3 and 5 m, so the distance sigma's
ratio is held to 30 % (at least :data:`MIN_SIGMA_SAMPLES` a side; recorded 1.07, 0.94,
0.92). The miss rates are 0 of those sightings on both sides, and the false balls at 3 and 5 m
are 56 / 48 and 93 / 82 events (pipeline / model), too few for a 30 % statement (relative
standard error of the ratio above 15 %): there the test asks only that the two are consistent
within two standard errors (``crossval.agreement``). The full run (docs/measurements.md) has
the sample for all of them."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from omnisoccer.cli import app
from omnisoccer.sim.camera import crossval as xv
from omnisoccer.vision.noise import NoiseCalibration


@pytest.fixture(scope="module")
def result() -> xv.CrossvalResult:
    return xv.run_crossval(seed=7, frames=450, ball_distances=xv.REPORT_DISTANCES_M)


def test_model_agrees_with_the_pipeline_at_1_3_5_m(result) -> None:
    rows = xv.agreement(result)
    assert len(rows) == 9
    for row in rows:
        if row.supported:
            assert row.verdict == "agree", row
        else:
            assert row.verdict == "consistent", row
    sigma = [r for r in rows if r.quantity == "ball.radial_sigma_m"]
    assert all(r.supported for r in sigma), sigma  # the sigma ratios are really tested
    assert all(min(r.n_pipeline, r.n_model) >= xv.MIN_SIGMA_SAMPLES for r in sigma)


def test_table_prints_both_sources_and_the_ratios(result) -> None:
    text = xv.format_table(result)
    for name in ("ball.radial_sigma_m", "posts.bearing_sigma_rad", "obstacles.miss_rate"):
        assert name in text
    assert "lines.found_share" in text and "ratio" in text


def test_curves_per_class(result) -> None:
    c = xv.curves(result.pipeline, result.line_candidates)
    sigma, n = c["ball.radial_sigma_m"].at(3.0)
    assert n > 100 and 0 < sigma < 0.05  # mm-level at 3 m on clean synthetic frames
    assert c["lines.points_per_frame"].n.sum() > 100 * result.pipeline.frames


def test_crossval_is_deterministic_for_a_seed() -> None:
    a = xv.run_crossval(seed=3, frames=12)
    b = xv.run_crossval(seed=3, frames=12)
    for src in ("pipeline", "model"):
        ea, eb = getattr(a, src).arrays(), getattr(b, src).arrays()
        for key in ea:
            np.testing.assert_array_equal(ea[key], eb[key], err_msg=f"{src}.{key}")


def test_refit_needs_no_shipped_calibration(monkeypatch) -> None:
    """``--write`` regenerates the file from scratch: nothing on its path reads the old one."""

    def refuse(*_a, **_k):
        raise AssertionError("the shipped calibration was read")

    monkeypatch.setattr(NoiseCalibration, "load", classmethod(refuse))
    res = xv.run_crossval(seed=4, frames=30, refit=True)
    assert res.refitted and res.calibration.frames == 30
    assert "crossval" in res.calibration.source


def test_cli_writes_a_loadable_calibration_and_a_plot(tmp_path) -> None:
    out, png = tmp_path / "cal.json", tmp_path / "cv.png"
    args = ["vision", "crossval", "--frames", "40", "--seed", "2"]
    res = CliRunner().invoke(app, [*args, "--write", str(out), "--plot", str(png)])
    assert res.exit_code == 0, res.output
    assert "agreement at 1, 3, 5 m" in res.output
    cal = NoiseCalibration.load(out)
    assert cal.frames == 40 and len(cal.ball_false_out_edges) == len(cal.ball_false_out_density) + 1
    assert png.stat().st_size > 10_000
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    res = CliRunner().invoke(
        app, ["vision", "crossval", "--frames", "10", "--calibration", str(bad)]
    )
    assert res.exit_code != 0 and "missing or unknown key" in res.output

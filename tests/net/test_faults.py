"""Fault injection: seeded loss, delay, jitter, duplication, reordering and bursts, with numbers."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.net.faults import FaultConfig, FaultConfigError, FaultInjector


def inj(seed: int = 1, **kw: float) -> FaultInjector:
    return FaultInjector(FaultConfig(**kw), np.random.default_rng(seed))


def test_clean_config_delivers_everything_at_once() -> None:
    f = inj()
    assert all(f.plan() == (0.0,) for _ in range(1000))
    assert (f.sent, f.lost) == (1000, 0)


def test_loss_delay_and_jitter_statistics() -> None:
    f = inj(loss=0.3, delay_s=0.1, jitter_s=0.05)
    plans = [f.plan() for _ in range(20_000)]
    lost = sum(1 for p in plans if not p)
    delays = np.array([p[0] for p in plans if p])
    assert abs(lost / 20_000 - 0.30) < 0.015
    assert delays.min() >= 0.05 - 1e-12 and delays.max() <= 0.15 + 1e-12
    assert abs(delays.mean() - 0.100) < 0.002
    assert abs(delays.std() - 0.05 / np.sqrt(3)) < 0.002  # uniform on [0.05, 0.15]


def test_duplicates_and_reordering() -> None:
    f = inj(duplicate=0.1, reorder=0.2, reorder_delay_s=0.05, delay_s=0.01)
    plans = [f.plan() for _ in range(20_000)]
    assert abs(sum(len(p) == 2 for p in plans) / 20_000 - 0.1) < 0.01
    held = sum(p[0] > 0.03 for p in plans)
    assert abs(held / 20_000 - 0.2) < 0.012
    assert f.duplicated == sum(len(p) == 2 for p in plans)


def test_burst_loss_has_the_configured_mean_length() -> None:
    f = inj(burst_enter=0.01, burst_exit=0.1)
    lost = np.array([not f.plan() for _ in range(100_000)])
    edges = np.flatnonzero(np.diff(lost.astype(np.int8)) == 1)
    runs = []
    for e in edges:
        rest = lost[e + 1 :]
        n = int(np.argmin(rest)) if not rest.all() else len(rest)
        runs.append(n)
    mean_run = float(np.mean(runs))
    assert 8.5 < mean_run < 11.5  # 1 / burst_exit = 10 packets
    # stationary loss = enter / (enter + exit) = 0.0909
    assert abs(lost.mean() - 0.01 / 0.11) < 0.02


def test_batch_plans_match_single_plans_statistically() -> None:
    cfg = {"loss": 0.2, "delay_s": 0.1, "jitter_s": 0.05, "duplicate": 0.05}
    batch = inj(7, **cfg).plan_batch(50_000)
    f = inj(8, **cfg)
    single = [f.plan() for _ in range(20_000)]
    lost = np.isnan(batch[:, 0])
    assert abs(lost.mean() - 0.2) < 0.01
    assert abs(lost.mean() - sum(not p for p in single) / 20_000) < 0.015
    dup = ~np.isnan(batch[:, 1])
    assert abs(dup.mean() - 0.05 * 0.8) < 0.005
    d = batch[~lost, 0]
    assert d.min() >= 0.05 and d.max() <= 0.15


def test_same_seed_same_fates() -> None:
    f1, f2, f3 = (inj(s, loss=0.3, delay_s=0.1, jitter_s=0.05) for s in (42, 42, 43))
    p1 = [f1.plan() for _ in range(500)]
    assert p1 == [f2.plan() for _ in range(500)]
    assert p1 != [f3.plan() for _ in range(500)]


@pytest.mark.parametrize(
    "kw",
    [
        {"loss": 1.5},
        {"loss": -0.1},
        {"delay_s": -1.0},
        {"jitter_s": float("nan")},
        {"burst_enter": 0.1, "burst_exit": 0.0},
    ],
    ids=["loss_above_1", "loss_negative", "negative_delay", "nan_jitter", "burst_never_ends"],
)
def test_bad_fault_config(kw: dict) -> None:
    with pytest.raises(FaultConfigError):
        FaultConfig(**kw)

"""AI Core: the team's play state from the ball's region and its ownership, by fuzzy logic.

Inputs, in the team's attack frame (the team attacks +x):

* ``region`` in [-1, 1]: the ball's x over half the field length (-1 own goal line, +1 the
  opponent's);
* ``ownership`` in [-1, 1]: -1 the opponents have the ball, +1 we do (:func:`ownership`).

Mamdani inference: three membership functions per input (own / middle / opponent half;
theirs / loose / ours), nine rules, four output sets over an "aggression" universe [0, 1] for
the play states ``defend < contain < build < attack`` (``net.messages.PLAY_STATES``), min for
AND, max aggregation, centroid defuzzification (scikit-fuzzy membership shapes).

Smoothness: the crisp aggression is low-passed (time constant ``tau_s``); the state follows
the band it falls in with a hysteresis ``margin``, moves **one neighbouring state at a time**,
and stays at least ``dwell_s`` in a state, so defence never jumps straight to attack. The
tuning is :class:`AiCoreParams` (a team preset's ``[play_state]`` table).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
import skfuzzy
from numpy.typing import NDArray
from pydantic import Field
from pydantic.dataclasses import dataclass as params_dataclass

from omnisoccer.core.config import RECORD_CONFIG
from omnisoccer.net.messages import PLAY_STATES

#: Rules: (region set, ownership set) -> output set, region/ownership sets 0, 1, 2.
_RULES: tuple[tuple[int, int, int], ...] = (
    (0, 0, 0),
    (1, 0, 1),
    (2, 0, 1),  # they have it: defend deep, contain higher up
    (0, 1, 0),
    (1, 1, 1),
    (2, 1, 2),  # loose ball
    (0, 2, 2),
    (1, 2, 2),
    (2, 2, 3),  # ours: build up, attack in their half
)


def _memberships(x: float, sets: tuple[tuple[float, float, float, float], ...]) -> list[float]:
    """Trapezoid memberships of scalar ``x`` in each set ``(a, b, c, d)`` of ``sets``
    (a <= b <= c <= d; a == b or c == d allowed): 0 outside [a, d], rising on [a, b), 1 on
    [b, c], falling on (c, d]. One call for an input's three sets."""
    out = []
    for a, b, c, d in sets:
        if x < a or x > d:
            out.append(0.0)
        elif x < b:
            out.append((x - a) / (b - a))
        elif x <= c:
            out.append(1.0)
        else:
            out.append((d - x) / (d - c))
    return out


_REGION = ((-2.0, -2.0, -0.6, 0.0), (-0.6, 0.0, 0.0, 0.6), (0.0, 0.6, 2.0, 2.0))
_OWNERSHIP = ((-2.0, -2.0, -0.5, 0.0), (-0.5, 0.0, 0.0, 0.5), (0.0, 0.5, 2.0, 2.0))


@params_dataclass(frozen=True, config=RECORD_CONFIG)
class AiCoreParams:
    """AI Core parameters (frozen; a team preset's ``[play_state]`` table).

    Attributes:
        tau_s: time constant (s) of the low-pass on the defuzzified aggression.
        margin: hysteresis (aggression units, of the universe [0, 1]) beyond a band edge
            before a state change.
        dwell_s: minimum time (s) in a state.
        resolution: points of the output universe.
    """

    tau_s: float = Field(default=0.6, gt=0)
    margin: float = Field(default=0.06, ge=0, lt=0.5)
    dwell_s: float = Field(default=1.0, ge=0)
    resolution: int = Field(default=101, ge=11, le=100_001)


class PlayStateResult(NamedTuple):
    """One AI Core tick: ``state`` (name), ``index`` into PLAY_STATES, smoothed ``value`` and
    raw defuzzified ``raw`` aggression in [0, 1] (a named tuple: one is made every cycle)."""

    state: str
    index: int
    value: float
    raw: float


def ownership(
    mate_distance: float, opponent_distance: float, owner: int, team: int, scale: float = 0.75
) -> float:
    """Ball ownership in [-1, 1] from who is nearer the ball and the model's owner.

    ``tanh((d_opponent - d_mate) / scale)`` from the nearest teammate's and the nearest
    opponent's distance (m) to the ball (``Situation.nearest_mate``, ``nearest_opponent``),
    pushed to at least +-0.8 when the world model names an owner team.
    """
    o = math.tanh((opponent_distance - mate_distance) / scale)
    if owner == team:
        o = max(o, 0.8)
    elif owner == 1 - team:
        o = min(o, -0.8)
    return o


@functools.lru_cache(maxsize=8)
def _output_sets(resolution: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The output universe (``resolution``,) on [0, 1] and the four play states' triangular
    sets on it (4, ``resolution``), read-only: every AI Core of a resolution shares them."""
    u = np.linspace(0.0, 1.0, resolution)
    out = np.stack(
        [
            skfuzzy.trimf(u, [0.0, 0.0, 1 / 3]),
            skfuzzy.trimf(u, [0.0, 1 / 3, 2 / 3]),
            skfuzzy.trimf(u, [1 / 3, 2 / 3, 1.0]),
            skfuzzy.trimf(u, [2 / 3, 1.0, 1.0]),
        ]
    )
    u.setflags(write=False)
    out.setflags(write=False)
    return u, out


class AiCore:
    """Fuzzy play-state decision with smoothing and neighbour-only transitions.

    Args:
        params: AI Core parameters.
    """

    def __init__(self, params: AiCoreParams | None = None) -> None:
        self.params = params = params or AiCoreParams()
        self._u, self._out = _output_sets(params.resolution)
        self._rows = list(self._out)  # the four output sets (resolution,), as row views
        self._agg, self._clipped = np.empty(params.resolution), np.empty(params.resolution)
        #: rule strengths (4,) -> their defuzzified centroid (:meth:`infer`)
        self._centroids: dict[tuple[float, ...], float] = {}
        self.reset()

    def reset(self) -> None:
        """Forget the history (the next tick starts from its own crisp value)."""
        self.t: float | None = None
        self.value = 0.5
        self.index = 1
        self.t_change = -math.inf

    def infer(self, region: float, owner: float) -> float:
        """The crisp aggression in [0, 1] for ``region`` and ``owner`` in [-1, 1] (no memory)."""
        mr, mo = _memberships(region, _REGION), _memberships(owner, _OWNERSHIP)
        strength = [0.0] * 4  # plain floats: nine rules on four numbers
        for r, o, out in _RULES:
            strength[out] = max(strength[out], min(mr[r], mo[o]))
        # The centroid depends on the four rule strengths alone: saturated inputs (a ball
        # deep in one half, a clear owner) repeat them, so each is worked out once.
        key = tuple(strength)
        value = self._centroids.get(key)
        if value is None:
            # Max aggregation of the output sets, each clipped at its rule's strength. A set
            # of strength 0 adds only zeros (memberships are >= 0), so the fired sets alone
            # are clipped and joined: min and max are exact, the array is that of all four.
            # ``np.add.reduce`` is ``ndarray.sum`` without its Python wrapper; the clipped
            # sets go into the core's own buffers (the centroid is worked out most cycles).
            agg, clipped = None, self._clipped
            for row, w in zip(self._rows, strength, strict=True):
                if w > 0.0:
                    if agg is None:
                        agg = np.minimum(row, w, out=self._agg)
                    else:
                        np.maximum(agg, np.minimum(row, w, out=clipped), out=agg)
            total = 0.0 if agg is None else float(np.add.reduce(agg))
            value = float(agg @ self._u / total) if total > 0 else 0.5
            if len(self._centroids) >= _CENTROIDS_MAX:
                self._centroids.clear()
            self._centroids[key] = value
        return value

    def tick(self, t: float, region: float, owner: float) -> PlayStateResult:
        """Advance to ``t`` (s) with the current ball region and ownership in [-1, 1]."""
        if not (math.isfinite(region) and math.isfinite(owner)):
            raise ValueError(f"AiCore.tick: region={region}, ownership={owner} must be finite")
        p = self.params
        raw = self.infer(min(1.0, max(-1.0, region)), min(1.0, max(-1.0, owner)))
        if self.t is None:
            self.value, self.index = raw, _band(raw)
            self.t_change = t
        else:
            a = 1.0 - math.exp(-max(0.0, t - self.t) / p.tau_s)
            self.value += a * (raw - self.value)
            if t - self.t_change >= p.dwell_s:
                step = _hysteresis_step(self.value, self.index, p.margin)
                if step:
                    self.index += step
                    self.t_change = t
        self.t = t
        return PlayStateResult(PLAY_STATES[self.index], self.index, self.value, raw)


#: At most this many centroids are kept (:meth:`AiCore.infer`); then they start afresh.
_CENTROIDS_MAX = 4096


def _band(v: float) -> int:
    return min(3, max(0, int(v * 4)))


def _hysteresis_step(v: float, index: int, margin: float) -> int:
    """+1 / -1 to move one state up / down, 0 to stay (band edges at 0.25, 0.5, 0.75)."""
    if index < 3 and v > (index + 1) / 4 + margin:
        return 1
    if index > 0 and v < index / 4 - margin:
        return -1
    return 0

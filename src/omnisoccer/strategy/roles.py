"""Role Engine: roles per play state, assignment by cost (Hungarian), per-robot hysteresis.

Roles: ``goalkeeper`` (one fixed robot), ``attacker`` (goes for the ball), ``supporter``
(offers a pass ahead of the ball), ``defender`` (covers the goal). :data:`ROLE_TABLE` lists,
per play state, the field roles in priority order; a team of ``n`` uses the first ``n - 1``.

Each cycle (in the attack frame, positions in m):

1. ``role_positions``: where each role slot would stand now;
2. ``propose``: ``scipy.optimize.linear_sum_assignment`` on the cost
   ``w * distance(robot, slot) + change_cost_m * (slot's role != robot's role)`` (Falcons
   charge for every change, docs/references.md); the attacker slot is the ball, with weight
   ``attacker_weight``, the others weight 1;
3. ``_table``: the play state's role table is used only once that state has lasted
   ``table_hold_s``, so a short excursion of the play state does not reshuffle the team;
4. ``hysteresis``: each robot's queue of the last ``queue_len`` proposals; a new role is taken
   only when it fills ``queue_share`` of the queue **and** the robot has held its role for
   ``min_hold_s`` (NuBot's minimum time); changes that would leave the team with more
   attackers than the table asks for are held back, so swaps happen together.

The tuning is :class:`RoleParams` (a team preset's ``[roles]`` table).
"""

from __future__ import annotations

import functools
import math
from collections import Counter, deque

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field
from pydantic.dataclasses import dataclass
from scipy.optimize import linear_sum_assignment

from omnisoccer.core.config import RECORD_CONFIG
from omnisoccer.net.messages import PLAY_STATES

ROLES: tuple[str, ...] = ("goalkeeper", "attacker", "supporter", "defender")

ROLE_TABLE: dict[str, tuple[str, ...]] = {
    "defend": ("attacker", "defender", "defender", "supporter", "defender"),
    "contain": ("attacker", "defender", "supporter", "defender", "supporter"),
    "build": ("attacker", "supporter", "defender", "supporter", "defender"),
    "attack": ("attacker", "supporter", "supporter", "defender", "supporter"),
}


class RoleError(ValueError):
    """Bad input to the Role Engine (unknown play state, mismatched arrays)."""


@dataclass(frozen=True, config=RECORD_CONFIG)
class RoleParams:
    """Role Engine parameters (frozen; a team preset's ``[roles]`` table).

    Attributes:
        change_cost_m: cost (m of distance) added for a slot whose role differs from the
            robot's current one.
        queue_len: proposals remembered per robot (one a station cycle).
        queue_share: share of the queue a new role must hold to be taken (0..1].
        min_hold_s: minimum time (s) between two role changes of one robot.
        table_hold_s: a new play state must last this long (s) before its role table is used.
        attacker_weight: weight (dimensionless) of the distance to the ball in the attacker
            slot's cost (getting to the ball first matters more than any other slot's
            position); the other slots weigh 1.
    """

    change_cost_m: float = Field(default=2.0, ge=0)
    queue_len: int = Field(default=45, ge=1, le=10_000)
    queue_share: float = Field(default=0.8, gt=0, le=1)
    min_hold_s: float = Field(default=4.0, ge=0)
    table_hold_s: float = Field(default=3.0, ge=0)
    attacker_weight: float = Field(default=3.0, gt=0)


@functools.lru_cache(maxsize=64)  # a few play states and team sizes, asked every cycle
def field_roles(play_state: str, n_field: int) -> tuple[str, ...]:
    """The ``n_field`` field-player roles of ``play_state``."""
    if play_state not in ROLE_TABLE:
        raise RoleError(f"field_roles: play state {play_state!r} not in {PLAY_STATES}")
    table = ROLE_TABLE[play_state]
    return tuple(table[i % len(table)] for i in range(n_field))


def role_positions(
    roles: tuple[str, ...], ball: NDArray[np.float64], hx: float, hy: float, penalty_depth: float
) -> NDArray[np.float64]:
    """(k, 2) where each role slot stands (attack frame, m); same-named slots spread out."""
    return np.array(role_places(roles, ball, hx, hy, penalty_depth), float).reshape(-1, 2)


def role_places(
    roles: tuple[str, ...], ball: NDArray[np.float64], hx: float, hy: float, penalty_depth: float
) -> list[float]:
    """:func:`role_positions` as a flat list ``[x0, y0, x1, y1, ...]`` of floats (m)."""
    bx, by = float(ball[0]), float(ball[1])
    out: list[float] = []  # x0, y0, x1, y1, ...
    seen: dict[str, int] = {}
    for role in roles:
        k = seen.get(role, 0)
        seen[role] = k + 1
        if role == "attacker":
            out += (bx, by)
        elif role == "supporter":
            side = -1.0 if by > 0 else 1.0
            side = side if k % 2 == 0 else -side
            y = min(max(by + side * 2.0, -hy + 0.7), hy - 0.7)
            out += (min(bx + 1.5, hx - 1.0), y)
        elif role == "defender":
            gx = -hx
            f = 0.4
            x = max(gx + penalty_depth + 0.5, gx + f * (bx - gx))
            y = f * by + (0.0 if k == 0 else (0.9 if k % 2 else -0.9))
            out += (min(x, bx - 0.8), y)
        else:
            out += (-hx + 0.3, 0.0)
    return out


def _costs(
    xy: list[list[float]],
    slots: list[float],
    weights: tuple[float, ...],
    change: tuple[tuple[float, ...], ...],
) -> list[list[float]]:
    """The Role Engine's cost (n rows of k) of robots at ``xy`` (rows ``[x, y]``, m) for the
    slots ``slots`` (flat ``[x0, y0, ...]``, m) with weights ``weights`` (k,) and change
    costs ``change`` (n rows of k, m): ``sqrt(dx^2 + dy^2) * w_j + change_ij``. Plain floats
    for the few robots and slots, per entry the IEEE operations of the array expression
    :func:`_cost_reference`, so its numbers to the bit."""
    sqrt = math.sqrt
    spots = list(zip(slots[0::2], slots[1::2], weights, strict=True))
    cost = []
    for (x, y), extra in zip(xy, change, strict=True):
        row = []
        for (sx, sy, w), c in zip(spots, extra, strict=True):
            dx, dy = x - sx, y - sy
            row.append(sqrt(dx * dx + dy * dy) * w + c)
        cost.append(row)
    return cost


def _cost_reference(
    xy: NDArray[np.float64],
    slots: NDArray[np.float64],
    weights: NDArray[np.float64],
    change: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The Role Engine's cost (n, k) of robots at ``xy`` (n, 2) for ``slots`` (k, 2) (m):
    ``w_j |xy_i - slot_j| + change_ij`` as array operations (weights (k,), change (n, k)):
    the readable twin of :func:`_costs`."""
    diff = xy[:, None] - slots
    sq = diff * diff
    return np.sqrt(sq[..., 0] + sq[..., 1]) * weights + change


def _finite(xy: NDArray[np.float64], ball: ArrayLike) -> bool:
    """Whether one robot's position ``xy`` (1, 2) and the ``ball`` (2,) are finite (m): its
    only slot's cost is then finite too (a non-finite one makes :meth:`RoleEngine.propose`
    raise, as it should)."""
    x, y = xy.tolist()[0]
    return math.isfinite(x + y + float(ball[0]) + float(ball[1]))


@functools.lru_cache(maxsize=32)
def _slot_weights(roles: tuple[str, ...], attacker_weight: float) -> tuple[float, ...]:
    """Per slot of ``roles``: its cost weight (the attacker's ``attacker_weight``, 1 for the
    others), one tuple per role table."""
    return tuple(float(attacker_weight) if r == "attacker" else 1.0 for r in roles)


@functools.lru_cache(maxsize=256)
def _change_cost(
    roles: tuple[str, ...], current: tuple[str, ...], change_cost: float
) -> tuple[tuple[float, ...], ...]:
    """(n, k) ``change_cost`` where slot ``j``'s role differs from robot ``i``'s ``current``
    one, else 0, as rows of floats. The robots' roles change a few times a match, so each
    team keeps reusing a handful of these."""
    return tuple(tuple(change_cost * (r != now) for r in roles) for now in current)


class RoleEngine:
    """Assigns field roles to robots every cycle with a hysteresis per robot.

    Args:
        params: parameters.
    """

    def __init__(self, params: RoleParams | None = None) -> None:
        self.params = params or RoleParams()
        self.current: dict[int, str] = {}
        self.t_change: dict[int, float] = {}
        self.queues: dict[int, deque[str]] = {}
        self.counts: dict[int, Counter[str]] = {}
        self.changes: dict[int, list[float]] = {}
        self.table_state = ""
        self._pending: tuple[str, float] = ("", 0.0)

    def propose(
        self,
        robots: NDArray[np.int64],
        xy: NDArray[np.float64],
        roles: tuple[str, ...],
        slots: NDArray[np.float64],
        ball: NDArray[np.float64],
    ) -> dict[int, str]:
        """The cost-optimal role per robot (no hysteresis)."""
        flat = np.asarray(slots, float).reshape(-1).tolist()
        return self._proposal(robots.tolist(), xy.tolist(), roles, flat)

    def _proposal(
        self,
        ids: list[int],
        xy: list[list[float]],
        roles: tuple[str, ...],
        slots: list[float],
    ) -> dict[int, str]:
        """:meth:`propose` of robots ``ids`` at ``xy`` (rows ``[x, y]``, m) for the slots
        ``slots`` (flat ``[x0, y0, x1, y1, ...]``, m, as :func:`role_places` gives them)."""
        p = self.params
        current = tuple(self.current.get(r, "") for r in ids)
        weights = _slot_weights(roles, p.attacker_weight)
        cost = _costs(xy, slots, weights, _change_cost(roles, current, p.change_cost_m))
        rows, cols = linear_sum_assignment(np.array(cost, float).reshape(len(ids), len(roles)))
        return {ids[r]: roles[c] for r, c in zip(rows.tolist(), cols.tolist(), strict=True)}

    def tick(
        self,
        t: float,
        robots: NDArray[np.int64],
        xy: NDArray[np.float64],
        play_state: str,
        ball: NDArray[np.float64],
        hx: float,
        hy: float,
        penalty_depth: float,
    ) -> dict[int, str]:
        """Roles of the field players ``robots`` (n,) at positions ``xy`` (n, 2), attack frame.

        Returns:
            robot id -> role for every robot in ``robots``.
        """
        robots = np.asarray(robots, int)
        xy = np.asarray(xy, float).reshape(-1, 2)
        if len(robots) != len(xy):
            raise RoleError(f"RoleEngine.tick: {len(robots)} robots but {len(xy)} positions")
        ids = robots.tolist()
        present = set(ids)
        for r in [r for r in self.current if r not in present]:
            self._forget(r)
        if not ids:
            return {}
        roles = field_roles(self._table(t, play_state), len(ids))
        if len(ids) == 1 and _finite(xy, ball):
            # One robot, one slot: the assignment of a finite 1 x 1 cost is that pair.
            proposal = {ids[0]: roles[0]}
        else:
            slots = role_places(roles, ball, hx, hy, penalty_depth)
            proposal = self._proposal(ids, xy.tolist(), roles, slots)
        p = self.params
        need = p.queue_share * p.queue_len  # proposals a new role must win in the queue
        wanted: dict[int, str] = {}
        for r, role in proposal.items():
            q = self.queues.get(r)
            if q is None:
                q = self.queues[r] = deque()
                self.counts[r] = Counter()
            counts = self.counts[r]
            q.append(role)
            counts[role] += 1
            if len(q) > p.queue_len:
                counts[q.popleft()] -= 1
            if r not in self.current:  # a new robot takes its proposal at once
                self._set(r, role, t)
                continue
            if not t - self.t_change[r] >= p.min_hold_s:
                continue  # changed too recently: no need to look at the queue
            best = max(counts, key=counts.__getitem__)
            if best != self.current[r] and counts[best] >= need:
                wanted[r] = best
        if wanted:
            self._apply(wanted, roles, t)
        return {r: self.current[r] for r in ids}

    # ------------------------------------------------------------ internals
    def _table(self, t: float, play_state: str) -> str:
        """The play state whose role table applies: a new state only once it has lasted."""
        field_roles(play_state, 1)  # validates the name
        if not self.table_state:
            self.table_state = play_state
        if play_state == self.table_state:
            self._pending = ("", t)
        elif play_state != self._pending[0]:
            self._pending = (play_state, t)
        elif t - self._pending[1] >= self.params.table_hold_s:
            self.table_state = play_state
        return self.table_state

    def _apply(self, wanted: dict[int, str], roles: tuple[str, ...], t: float) -> None:
        """Take the wanted changes that do not leave the team worse off than the table asks."""
        target = Counter(roles)

        def mismatch(assign: dict[int, str]) -> int:
            c = Counter(assign.values())
            return sum(abs(c[k] - target[k]) for k in set(c) | set(target))

        def attackers_ok(assign: dict[int, str]) -> bool:
            return Counter(assign.values())["attacker"] <= max(1, target["attacker"])

        base = mismatch(self.current)
        trial = {**self.current, **wanted}
        if mismatch(trial) <= base and attackers_ok(trial):
            chosen = wanted
        else:
            chosen = {}
            for r, role in sorted(wanted.items()):
                trial = {**self.current, **chosen, r: role}
                if mismatch(trial) <= base and attackers_ok(trial):
                    chosen[r] = role
        for r, role in chosen.items():
            self._set(r, role, t)

    def _set(self, r: int, role: str, t: float) -> None:
        if self.current.get(r) != role:
            if r in self.current:
                self.changes.setdefault(r, []).append(t)
            self.current[r] = role
            self.t_change[r] = t

    def _forget(self, r: int) -> None:
        for d in (self.current, self.t_change, self.queues, self.counts):
            d.pop(r, None)

    def change_times(self, robot: int) -> list[float]:
        """Times (s) at which ``robot`` changed role (its first role not counted)."""
        return list(self.changes.get(robot, []))

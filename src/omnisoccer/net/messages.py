"""Message types between robot agents and the ground station (version 4).

Only the *types* live here; the codec (generic over these dataclasses) and the transports are
elsewhere in ``net/``. Every field is one of: ``int``, ``float``, ``str``, ``bool``, ``None``,
a tuple of those, a numpy float64 array of the shape given in its table (``k`` rows: any
number up to a stated maximum), a nested message dataclass, or a tuple of nested message
dataclasses. All messages are frozen.

Frames and units: one global field frame (FCS) for both teams: origin at the centre spot, +x
towards the goal the **home** team (team 0) attacks, +y to the left of +x, heading counter-
clockwise from +x in (-pi, pi]. The away team (team 1) attacks -x. Metres, seconds, radians.

Robot ids are match-wide integers (home 0..n-1, away n..2n-1 in the simulator; any unique ints
are fine). Teams: 0 home, 1 away. ``-1`` means "none" wherever an index is expected.

Sightings travel as rows of one array per kind (``Observation.balls``, ``.obstacles``), not as
one message each: a station opens ten observations of six sightings per 30 Hz cycle and fuses
them with array operations. Their columns (:data:`COL_X` .. :data:`COL_TEAM`):

| column | ball | obstacle | Type (Unit) | meaning |
|---|---|---|---|---|
| ``COL_X``, ``COL_Y`` | 0, 1 | 0, 1 | float (m) | position, FCS (ball: ground; obstacle: centre) |
| ``COL_DISTANCE`` | 2 | 2 | float (m), >= 0 | distance from the observing robot's centre |
| ``COL_SIGMA`` | 3 | 3 | float (m), > 0 | 1-sigma position error (camera + own pose), isotropic |
| ``COL_CONFIDENCE`` | 4 | 4 | float ([0, 1]) | detector confidence |
| ``COL_BEARING`` | 5 | 5 | float (rad), in [-pi, pi] | direction of the line of sight, FCS |
| ``COL_SIGMA_RADIAL`` | 6 | 6 | float (m), > 0 | camera's 1-sigma error along the line of sight |
| ``COL_SIGMA_TANGENTIAL`` | 7 | 7 | float (m), > 0 | camera's 1-sigma error across it |
| ``COL_RADIUS`` | | 8 | float (m), > 0 | half the seen width |
| ``COL_TEAM`` | | 9 | float, one of -1, 0, 1 | marker team if seen (0 home, 1 away), -1 unknown |

A sighting's covariance in the field frame (:func:`sighting_covariance`) is its camera part,
``R(b) diag(sigma_radial^2, sigma_tangential^2) R(b)'`` (``b`` the bearing, ``R`` the rotation
by it), which the robot's sensor model gives for the sighting's distance and bearing, plus its
robot's pose covariance (``Observation.pose_cov``) carried to the point, ``J pose_cov J'`` with
``J = [[1, 0, -d sin b], [0, 1, d cos b]]``. ``COL_SIGMA`` is its isotropic summary, the root of
half its trace: ``sqrt((sigma_radial^2 + sigma_tangential^2) / 2 + var_xy + d^2 var_theta)``
(``var_xy`` the mean of the pose's x and y variances).

Worked example: a home robot at ``pose_fcs = [-2, 1, pi/2]`` faces the +y touch line; a ball
it sees 1 m straight ahead, 1.5 cm sigma, is the row ``ball_rows([-2, 2], 1.0, 0.015)`` =
``[[-2, 2, 1, 0.015, 1, 0, 0.015, 0.015]]`` (no camera part given: isotropic, the sigma's);
with its camera's 2 cm along and 1 cm across the line of sight, pointing +y,
``ball_rows([-2, 2], 1.0, 0.015, bearing=pi/2, sigma_radial=0.02, sigma_tangential=0.01)``.

``MESSAGE_VERSION`` names this layout on the wire; a change a peer cannot read raises it.
Sightings are rows of ``Observation.balls`` (k, 8) and ``.obstacles`` (k, 10); a world model's
teammates and opponents are tables (:class:`Teammates`, :class:`Opponents`: one array or tuple
per column, one row per robot or track); the station sends one :class:`Assignments` table per
cycle (one row per robot, sealed once, the same frame to every robot), of which
:class:`Assignment` is a robot's own row and is never sent alone.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from operator import itemgetter
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

MESSAGE_VERSION = 5

#: Columns of a sighting row (see the module's table): a ball row has the first eight, an
#: obstacle row all ten.
(
    COL_X,
    COL_Y,
    COL_DISTANCE,
    COL_SIGMA,
    COL_CONFIDENCE,
    COL_BEARING,
    COL_SIGMA_RADIAL,
    COL_SIGMA_TANGENTIAL,
    COL_RADIUS,
    COL_TEAM,
) = range(10)
BALL_COLUMNS = 8
OBSTACLE_COLUMNS = 10
#: Most sightings one observation may carry (more are refused; a robot sends its nearest).
MAX_BALLS = 16
MAX_OBSTACLES = 32
#: Most rows a world model's :class:`Teammates` or :class:`Opponents` table may hold.
MAX_ROWS = 64

#: Play states of the AI Core, ordered from most defensive to most offensive. A transition is
#: only ever to a neighbour in this tuple.
PLAY_STATES: tuple[str, ...] = ("defend", "contain", "build", "attack")

#: Referee commands a :class:`GameState` may carry (MSL RefBox 2.0 names, see docs/msl-protocol.md).
REFEREE_COMMANDS: tuple[str, ...] = (
    "STOP",
    "START",
    "KICKOFF",
    "FREEKICK",
    "GOALKICK",
    "THROWIN",
    "CORNER",
    "PENALTY",
    "DROP_BALL",
    "PARK",
    "END_PART",
    "HALF_TIME",
    "END_GAME",
)


class MessageError(ValueError):
    """A message with a field of the wrong shape or value; the text names the type and field."""


def _frozen(a: np.ndarray) -> bool:
    """Whether nobody can write ``a``'s data: read-only all the way down to memory it owns or
    to immutable bytes (another message's field, a decoded packet)."""
    base: object = a
    while isinstance(base, np.ndarray):
        if base.flags.writeable:
            return False
        base = base.base
    return base is None or isinstance(base, bytes)


_F64 = np.dtype(np.float64)
_NRT = "numba.core.runtime._nrt_python"  # numba's runtime: the type of its memory records


def _memory_type() -> type | None:
    """numba's memory record type, once its runtime is loaded (None before, or if this numba
    has none); looked up once."""
    global _MEMORY
    if _MEMORY is None:
        _MEMORY = getattr(sys.modules.get(_NRT), "_MemInfo", None)
    return _MEMORY


_MEMORY: type | None = None  # numba's memory record type, once found (_memory_type)


def _arr(value: object, shape: tuple[int, ...], owner: str, name: str) -> NDArray[np.float64]:
    """``value`` as a frozen, finite float64 array of ``shape`` (``-1`` first: any number of
    rows); copied unless it is frozen already."""
    if type(value) is np.ndarray and value.dtype is _F64 and _frozen(value):
        return _checked_array(value, shape, owner, name)  # immutable: sharing cannot alias
    try:
        a = np.array(value, dtype=np.float64)  # copy: never alias the producer's arrays
    except ValueError as e:  # ragged rows, a string
        raise MessageError(f"{owner}.{name}: not a float array of shape {shape}: {e}") from None
    if a.ndim == 1 and a.size == 0 and len(shape) > 1:
        a = a.reshape((0, *shape[1:]))  # no rows, written as () or []
    a.setflags(write=False)
    return _checked_array(a, shape, owner, name)


def _check_shape(a: NDArray[np.float64], shape: tuple[int, ...], owner: str, name: str) -> None:
    got = a.shape
    if got != shape and (shape[0] != -1 or got[1:] != shape[1:] or len(got) != len(shape)):
        raise MessageError(f"{owner}.{name}: shape {got}, expected {shape}")


def _checked_array(
    a: NDArray[np.float64], shape: tuple[int, ...], owner: str, name: str
) -> NDArray[np.float64]:
    """``a`` (float64, frozen) if it has ``shape`` and is finite, else MessageError."""
    _check_shape(a, shape, owner, name)
    # The sum is finite iff every element is (barring overflow, which the full check catches);
    # a Python sum of these few floats is cheaper than a NumPy reduction.
    values = (a if a.ndim == 1 else a.ravel()).tolist()
    if not math.isfinite(sum(values)) and not np.isfinite(a).all():
        raise MessageError(f"{owner}.{name}: not finite: {a.tolist()}")
    return a


def _unit(obj: object, name: str) -> None:
    v = getattr(obj, name)
    if not 0.0 <= v <= 1.0:
        raise MessageError(f"{type(obj).__name__}.{name} = {v}: must lie in [0, 1]")


def _zeros(*shape: int) -> NDArray[np.float64]:
    return np.zeros(shape)


def _check_rows(a: NDArray[np.float64], n_max: int, where: str) -> None:
    """Raise :class:`MessageError` unless the sighting rows ``a`` (k, 8) or (k, 10) (shape
    and finiteness checked already) are at most ``n_max`` and every value lies in its column's
    range (distance >= 0, sigma > 0, confidence in [0, 1], bearing in [-pi, pi], radial and
    tangential sigma > 0; radius > 0, team -1, 0 or 1).

    One pass over the rows as Python floats: for the few rows an observation has, that is
    several times cheaper than NumPy comparisons and reductions, whose per-call cost is what a
    station opening ten observations a cycle pays.
    """
    if len(a) > n_max:
        raise MessageError(f"{where}: {len(a)} rows, at most {n_max}")
    rule = (
        "distance >= 0, sigma > 0, confidence in [0, 1], bearing in [-pi, pi], "
        "sigma_radial > 0, sigma_tangential > 0"
    )
    if a.shape[1] == BALL_COLUMNS:
        for i, (_, _, d, s, c, b, sr, st) in enumerate(a.tolist()):
            if not (
                d >= 0.0
                and s > 0.0
                and 0.0 <= c <= 1.0
                and -_PI <= b <= _PI
                and sr > 0.0
                and st > 0.0
            ):
                raise MessageError(f"{where}[{i}] = {a[i].tolist()}: needs {rule}")
        return
    for i, (_, _, d, s, c, b, sr, st, r, team) in enumerate(a.tolist()):
        if not (
            d >= 0.0
            and s > 0.0
            and 0.0 <= c <= 1.0
            and -_PI <= b <= _PI
            and sr > 0.0
            and st > 0.0
            and r > 0.0
            and team in _TEAMS
        ):
            raise MessageError(
                f"{where}[{i}] = {a[i].tolist()}: needs {rule}, radius > 0, team -1, 0 or 1"
            )


_TEAMS = (-1.0, 0.0, 1.0)  # an obstacle row's marker team: unknown, home, away
_PI = math.pi


def ball_rows(
    pos_fcs: ArrayLike,
    distance: ArrayLike,
    sigma: ArrayLike,
    confidence: ArrayLike = 1.0,
    bearing: ArrayLike = 0.0,
    sigma_radial: ArrayLike | None = None,
    sigma_tangential: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Rows of :attr:`Observation.balls`, (k, 8), from ``k`` ball sightings' values.

    Each argument is one value per sighting or one value for all of them; the values are
    checked when the :class:`Observation` is built.

    Args:
        pos_fcs: (k, 2) ground positions (m, FCS), or (2,) for one sighting.
        distance: (k,) distances from the observing robot's centre (m).
        sigma: (k,) isotropic 1-sigma position errors (m), camera and pose.
        confidence: (k,) detector confidences in [0, 1].
        bearing: (k,) directions of the lines of sight (rad, FCS).
        sigma_radial: (k,) the camera's 1-sigma errors along them (m); default ``sigma``.
        sigma_tangential: (k,) the camera's 1-sigma errors across them (m); default
            ``sigma``.

    Example: ``ball_rows([-2.0, 2.0], 1.0, 0.015)`` is
    ``[[-2, 2, 1, 0.015, 1, 0, 0.015, 0.015]]``.
    """
    sr = sigma if sigma_radial is None else sigma_radial
    st = sigma if sigma_tangential is None else sigma_tangential
    return _rows(BALL_COLUMNS, pos_fcs, (distance, sigma, confidence, bearing, sr, st))


def obstacle_rows(
    pos_fcs: ArrayLike,
    distance: ArrayLike,
    sigma: ArrayLike,
    radius: ArrayLike = 0.25,
    confidence: ArrayLike = 1.0,
    team: ArrayLike = -1,
    bearing: ArrayLike = 0.0,
    sigma_radial: ArrayLike | None = None,
    sigma_tangential: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Rows of :attr:`Observation.obstacles`, (k, 10), from ``k`` obstacle sightings' values
    (one per sighting or one for all, as :func:`ball_rows`).

    Args:
        pos_fcs: (k, 2) centres (m, FCS), or (2,) for one sighting.
        distance: (k,) distances from the observing robot's centre (m).
        sigma: (k,) isotropic 1-sigma position errors (m), camera and pose.
        radius: (k,) half the seen widths (m).
        confidence: (k,) detector confidences in [0, 1].
        team: (k,) marker teams (0 home, 1 away), -1 unknown.
        bearing: (k,) directions of the lines of sight (rad, FCS).
        sigma_radial: (k,) the camera's 1-sigma errors along them (m); default ``sigma``.
        sigma_tangential: (k,) ... across them (m); default ``sigma``.
    """
    sr = sigma if sigma_radial is None else sigma_radial
    st = sigma if sigma_tangential is None else sigma_tangential
    return _rows(
        OBSTACLE_COLUMNS, pos_fcs, (distance, sigma, confidence, bearing, sr, st, radius, team)
    )


def _rows(n_cols: int, pos_fcs: ArrayLike, rest: tuple[ArrayLike, ...]) -> NDArray[np.float64]:
    pos = np.asarray(pos_fcs, dtype=np.float64)
    if pos.ndim == 1:
        pos = pos.reshape(-1, 2) if pos.size == 0 else pos[None]  # none, or one sighting
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise MessageError(f"sighting positions: shape {pos.shape}, expected (k, 2) or (2,)")
    out = np.empty((len(pos), n_cols))
    out[:, :2] = pos
    for j, v in enumerate(rest, start=COL_DISTANCE):
        out[:, j] = v
    return out


def sighting_covariance(
    rows: NDArray[np.float64], pose_cov: ArrayLike | None = None
) -> NDArray[np.float64]:
    """The field-frame covariances (k, 2, 2) (m^2) of sighting rows (k, 8) or (k, 10): the
    camera part ``R(b) diag(sigma_radial^2, sigma_tangential^2) R(b)'`` plus, if given, the
    observing robot's ``pose_cov`` (3, 3) (m^2, rad^2) carried to each point,
    ``J pose_cov J'`` with ``J = [[1, 0, -d sin b], [0, 1, d cos b]]`` (see the module's
    table)."""
    a = np.asarray(rows, float)
    d, b = a[:, COL_DISTANCE], a[:, COL_BEARING]
    c, s = np.cos(b), np.sin(b)
    r2, t2 = a[:, COL_SIGMA_RADIAL] ** 2, a[:, COL_SIGMA_TANGENTIAL] ** 2
    cov = np.empty((len(a), 2, 2))
    cov[:, 0, 0] = c * c * r2 + s * s * t2
    cov[:, 1, 1] = s * s * r2 + c * c * t2
    cov[:, 0, 1] = cov[:, 1, 0] = c * s * (r2 - t2)
    if pose_cov is not None:
        p = np.asarray(pose_cov, float)
        jac = np.zeros((len(a), 2, 3))
        jac[:, 0, 0] = jac[:, 1, 1] = 1.0
        jac[:, 0, 2], jac[:, 1, 2] = -d * s, d * c
        cov += jac @ p @ jac.transpose(0, 2, 1)
    return cov


class _Plan(NamedTuple):
    """How a message type's fields are built and checked, worked out once per type.

    Attributes:
        names: the init fields, in declaration order (the wire's order).
        keys: the same, as a set (for :meth:`_Message.replace`'s argument check).
        arrays: ``(index in names, name, shape)`` of each array field (``_ARRAYS``).
        columns: a table's columns (:class:`_Table`): the init fields but its ``_HEADER``
            ones; empty for any other message.
        tuples: the columns that are tuples (not arrays).
        column_values: a table's column values from its fields' dict, one tuple in
            ``columns``' order (None for any other message).
        shapes: ``(name, ndim, skip, tail)`` of each array field, in declaration order,
            for :meth:`_Message.owned`'s shape test: an array ``a`` has the field's shape iff
            ``a.ndim == ndim and a.shape[skip:] == tail`` (``skip`` 1 with any number of
            rows, ``tail`` then the shape after them; else 0 and the whole shape).
    """

    names: tuple[str, ...]
    keys: frozenset[str]
    arrays: tuple[tuple[int, str, tuple[int, ...]], ...]
    columns: tuple[str, ...]
    tuples: tuple[str, ...]
    column_values: Callable[[dict[str, Any]], tuple[Any, ...]] | None
    shapes: tuple[tuple[str, int, int, tuple[int, ...]], ...]


@functools.cache
def _plan(cls: type[_Message]) -> _Plan:
    names = tuple(f.name for f in dataclasses.fields(cls) if f.init)  # type: ignore[arg-type]
    shapes = cls._ARRAYS
    header = getattr(cls, "_HEADER", None)
    columns = () if header is None else tuple(n for n in names if n not in header)
    arrays = tuple((i, n, shapes[n]) for i, n in enumerate(names) if n in shapes)
    return _Plan(
        names,
        frozenset(names),
        arrays,
        columns,
        tuple(n for n in columns if n not in shapes),
        _values_of(columns) if columns else None,
        tuple((n, len(s), int(s[0] == -1), s[s[0] == -1 :]) for _, n, s in arrays),
    )


def _values_of(names: tuple[str, ...]) -> Callable[[dict[str, Any]], tuple[Any, ...]]:
    """A function of a dict that gives its values of ``names`` as one tuple, in order."""
    if len(names) == 1:
        (name,) = names
        return lambda d: (d[name],)
    return itemgetter(*names)


def _tuple_columns(fields: dict[str, Any], names: tuple[str, ...]) -> None:
    """Each of the fields ``names`` (a table's tuple columns) made a tuple in place: an
    array by its ``tolist()``, any other iterable as it is; a tuple is kept."""
    for name in names:
        v = fields[name]
        if type(v) is not tuple:
            fields[name] = tuple(v.tolist() if isinstance(v, np.ndarray) else v)


class _Message:
    """What every message type shares: its arrays (``_ARRAYS``: field -> shape, ``-1`` for
    any number of rows) are frozen float64 arrays of that shape, finite, and ``_check`` holds
    its other invariants.

    Built in code, ``__post_init__`` copies the arrays it is given (a message never aliases
    its producer's arrays); :meth:`owned` takes over fresh arrays its caller made for it
    instead, with the same checks. Decoded (``net.wire_schema`` calls :meth:`__wire_build__`), the
    same checks run on the decoded values without the dataclass constructor and without
    copies: decoded arrays are read-only views of the packet's bytes, already frozen and of
    their declared shapes (the codec checks ``__wire_shapes__``, which is ``_ARRAYS``). A
    station opens ten observations per cycle, so this is its hot path. :meth:`replace`
    changes a message without checking again what did not change. Both fill the instance's
    dict directly (a frozen dataclass's constructor sets each field through
    ``object.__setattr__``, several times the cost).
    """

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {}
    __wire_shapes__: ClassVar[dict[str, tuple[int, ...]]] = {}

    def __post_init__(self) -> None:
        # The instance's dict directly, as the builders below (a station builds three tables
        # a cycle). A table's tuple columns given as lists or arrays become tuples.
        plan, fields, owner = _plan(type(self)), self.__dict__, type(self).__name__
        _tuple_columns(fields, plan.tuples)
        for _, name, shape in plan.arrays:
            fields[name] = _arr(fields[name], shape, owner, name)
        self._check()

    def _check(self) -> None:
        """Raise :class:`MessageError` if a field breaks an invariant (arrays aside)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.__wire_shapes__ = cls._ARRAYS  # the codec's Struct requires them (net.codec)

    @classmethod
    def __wire_build__(cls, fields: dict[str, Any], arrays: tuple[Any, ...]) -> Any:
        """The message of decoded ``fields`` (every init field by name, in declaration
        order), checked as construction checks it. ``arrays``: the ``_ARRAYS`` fields, in
        declaration order, each of its shape (the codec's Struct requires the shapes
        ``__wire_shapes__`` declares), read-only, C-contiguous, native float64."""
        plan, owner = _plan(cls), cls.__name__
        # One sum over every array's values (as in _checked_array), read from their bytes:
        # the codec's arrays are C-contiguous native float64. Half the cost of a sum of each
        # array's tolist(). Not finite: which one (or an overflow)?
        if not math.isfinite(sum(memoryview(b"".join(arrays)).cast("d"))):
            for _, name, shape in plan.arrays:
                _checked_array(fields[name], shape, owner, name)
        obj = object.__new__(cls)
        obj.__dict__.update(fields)
        obj._check()
        return obj

    @classmethod
    def owned(cls, **fields: Any) -> Any:
        """The message of ``fields`` (every init field by name) whose arrays the caller made
        for it and hands over: each a fresh float64 array of its declared shape that nobody
        else holds (C-contiguous, not a view). They are frozen and kept without a copy, and
        checked as a decoded message's are: shapes, then one sum over all arrays' bytes for
        finiteness, then ``_check``. A compiled kernel's fresh array counts as one (its
        base numba's memory record, held by it alone: not a view of the kernel's input nor
        of another array it returned). Anything else (a view, another dtype, a list) is taken
        as the constructor takes it (copied unless frozen). A field that breaks an invariant
        sends the whole to the constructor, so the error is the constructor's, word for word.

        Raises:
            MessageError: a field breaks an invariant.
            TypeError: a field missing or unknown.
        """
        plan, owner = _plan(cls), cls.__name__
        # In declaration order: the keywords' own dict when they came so (it is this call's;
        # every field then, none unknown).
        if tuple(fields) == plan.names:
            out = fields
        elif fields.keys() != plan.keys:
            raise TypeError(
                f"{owner}.owned: needs every field; missing {set(plan.keys - fields.keys())}, "
                f"unknown {set(fields.keys() - plan.keys)}"
            )
        else:
            out = {n: fields[n] for n in plan.names}
        _tuple_columns(out, plan.tuples)  # a table's tuple columns, as the constructor
        memory = _memory_type()  # None: numba not loaded (or without it): such arrays copied
        arrays: list[NDArray[np.float64]] = []
        try:
            for name, ndim, skip, tail in plan.shapes:  # in declaration order
                a = out[name]
                # Ours to keep: an array of the field's shape, native float64 (a compiled
                # kernel's descriptor too), C-contiguous, and its memory its own (no base),
                # or a compiled kernel's fresh memory (see the docstring): its base numba's
                # record, with no parent Python object (not a view of an array passed into
                # the kernel), held once (NRT count 1: no other array the kernel returned
                # or kept shares it) and from Python by ``a`` only. ``a.base`` each time,
                # never held in a local: the count is then a's reference and the
                # attribute's fresh one.
                if (
                    type(a) is np.ndarray
                    and a.dtype == _F64
                    and a.ndim == ndim
                    and a.shape[skip:] == tail
                    and a.flags.c_contiguous
                    and (
                        a.base is None
                        or (
                            type(a.base) is memory
                            and a.base.parent is None
                            and a.base.refcount == 1
                            and sys.getrefcount(a.base) == 2
                        )
                    )
                ):
                    a.setflags(write=False)
                else:  # the constructor's way (its shape error, if any, sends us there)
                    out[name] = a = _arr(a, cls._ARRAYS[name], owner, name)
                    if not a.flags.c_contiguous:
                        a = np.ascontiguousarray(a)  # for the sum's bytes only
                arrays.append(a)
            if arrays and not math.isfinite(sum(memoryview(b"".join(arrays)).cast("d"))):
                raise MessageError(f"{owner}: not finite")  # which one: the constructor's
            obj = object.__new__(cls)
            obj.__dict__.update(out)
            obj._check()
        except MessageError:
            return cls(**fields)  # raises the constructor's error (or, on overflow, builds)
        return obj

    @classmethod
    def _sealed_arrays(cls, **fields: Any) -> Any:
        """The message of ``fields`` (every init field by name, in declaration order) whose
        arrays its producer made and checked itself: each a fresh C-contiguous native float64
        array of its declared shape that nobody else holds (as :meth:`owned` keeps them),
        every value finite. Only the other invariants are checked here (a table's tuple
        columns become tuples, then ``_check``; a field that breaks one sends the whole to
        the constructor, for its error word for word); the arrays are frozen and kept.

        For a producer that checks the finiteness of what it makes itself: the opponent
        tracks' report in the kernel that makes it (``worldmodel.tracks``), the station's
        ball and teammates as the Python floats it builds them from (``worldmodel.fusion``).
        Anyone else: :meth:`owned`.
        """
        plan = _plan(cls)
        _tuple_columns(fields, plan.tuples)  # a table's tuple columns, as the constructor
        obj = object.__new__(cls)
        obj.__dict__.update(fields)
        try:
            obj._check()
        except MessageError:
            return cls(**fields)  # raises the constructor's error
        for _, name, _ in plan.arrays:
            fields[name].setflags(write=False)
        return obj

    def replace(self, **changes: Any) -> Any:
        """A copy with ``changes`` (init fields by name), checked as construction checks
        it: the changed arrays are copied unless frozen and checked, the unchanged fields
        are this message's (its arrays frozen and checked already), and ``_check`` runs on
        the whole. What ``dataclasses.replace`` gives, without the frozen constructor's
        per-field ``object.__setattr__`` and without checking the unchanged arrays again.

        Raises:
            MessageError: a changed field breaks an invariant.
            TypeError: an unknown field.
        """
        cls = type(self)
        plan = _plan(cls)
        if not changes.keys() <= plan.keys:
            raise TypeError(f"{cls.__name__}.replace: unknown fields {changes.keys() - plan.keys}")
        obj = object.__new__(cls)
        fields = obj.__dict__
        fields.update(self.__dict__)
        fields.update(changes)
        for _, name, shape in plan.arrays:  # in declaration order, as construction
            if name in changes:
                fields[name] = _arr(changes[name], shape, cls.__name__, name)
        obj._check()
        return obj


# ------------------------------------------------------------------ agent -> station
@dataclass(frozen=True)
class Observation(_Message):
    """Everything one robot tells the ground station about one camera cycle.

    | field | type (unit) | meaning |
    |---|---|---|
    | robot | int | sender's robot id |
    | team | int | sender's team, 0 home / 1 away |
    | t | float (s) | capture time of the camera frame |
    | pose_fcs | float64 (3,) (m, m, rad) | own pose estimate ``[x, y, theta]`` |
    | pose_cov | float64 (3, 3) (m^2, rad^2) | its covariance |
    | pose_confidence | float ([0, 1]) | localization's confidence |
    | velocity_fcs | float64 (3,) (m/s, rad/s) | own velocity ``[vx, vy, omega]`` |
    | balls | float64 (k, 8) (m, [0, 1], rad) | ball sightings ``[x, y, distance, sigma, ...]`` |
    | obstacles | float64 (k, 10) (m, [0, 1], rad, team) | the ball columns, radius, team |
    | ball_engaged | int | kicker index holding the ball in its mouth, -1 none |
    | kicker_ready | tuple[bool] | per kicker: charged |

    Sighting rows: one per sighting, columns as in the module's table (position, distance,
    sigma, confidence, bearing, the camera's radial and tangential sigmas), at most
    :data:`MAX_BALLS` and :data:`MAX_OBSTACLES` (usually 0 or 1 ball). Build them with
    :func:`ball_rows` and :func:`obstacle_rows`; no sightings: an empty sequence (the default).
    """

    robot: int
    team: int
    t: float
    pose_fcs: NDArray[np.float64]
    pose_cov: NDArray[np.float64] = field(default_factory=lambda: np.eye(3) * 1e-2)
    pose_confidence: float = 1.0
    velocity_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(3))
    balls: NDArray[np.float64] = field(default_factory=lambda: _zeros(0, BALL_COLUMNS))
    obstacles: NDArray[np.float64] = field(default_factory=lambda: _zeros(0, OBSTACLE_COLUMNS))
    ball_engaged: int = -1
    kicker_ready: tuple[bool, ...] = ()

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {
        "pose_fcs": (3,),
        "pose_cov": (3, 3),
        "velocity_fcs": (3,),
        "balls": (-1, BALL_COLUMNS),
        "obstacles": (-1, OBSTACLE_COLUMNS),
    }

    def _check(self) -> None:
        self._check_scalars()
        _check_rows(self.balls, MAX_BALLS, "Observation.balls")
        _check_rows(self.obstacles, MAX_OBSTACLES, "Observation.obstacles")

    def _check_scalars(self) -> None:
        _unit(self, "pose_confidence")
        if self.team not in (0, 1):
            raise MessageError(f"Observation.team = {self.team}: must be 0 or 1")

    @classmethod
    def _sealed(
        cls,
        robot: int,
        team: int,
        t: float,
        pose_fcs: NDArray[np.float64],
        pose_cov: NDArray[np.float64],
        pose_confidence: float,
        velocity_fcs: NDArray[np.float64],
        balls: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        ball_engaged: int,
        kicker_ready: tuple[bool, ...],
    ) -> Observation:
        """The observation of these fields, whose arrays its producer made and checked itself:
        each a C-contiguous native float64 array of its declared shape that nobody else can
        write (fresh, or read-only and its own memory), every value finite, and the sighting
        rows within the counts and ranges :func:`_check_rows` states. Only the other
        invariants are checked here (a field that breaks one sends the whole to the
        constructor, for its error word for word); the arrays are frozen and kept.

        For a compiled producer that checks what it makes in the same pass: the robot's
        sightings (``worldmodel.sightings``, whose row check is tested against
        :func:`_check_rows`), one message per camera frame. Anyone else: :meth:`owned`.
        """
        obj = object.__new__(cls)
        obj.__dict__.update(
            robot=robot,
            team=team,
            t=t,
            pose_fcs=pose_fcs,
            pose_cov=pose_cov,
            pose_confidence=pose_confidence,
            velocity_fcs=velocity_fcs,
            balls=balls,
            obstacles=obstacles,
            ball_engaged=ball_engaged,
            kicker_ready=kicker_ready,
        )
        try:
            obj._check_scalars()
        except MessageError:
            return cls(**obj.__dict__)  # raises the constructor's error
        pose_fcs.setflags(write=False)
        pose_cov.setflags(write=False)
        velocity_fcs.setflags(write=False)
        balls.setflags(write=False)
        obstacles.setflags(write=False)
        return obj

    @property
    def pose_sigma_xy(self) -> float:
        """1-sigma position error (m): the root of the mean of the x and y variances."""
        return float(np.sqrt(max(0.5 * (self.pose_cov[0, 0] + self.pose_cov[1, 1]), 0.0)))


@dataclass(frozen=True)
class Heartbeat(_Message):
    """A liveness packet, sent by agents and the station at least once a second.

    | field | type (unit) | meaning |
    |---|---|---|
    | sender | int | robot id, or -1 for the ground station |
    | team | int | sender's team |
    | t | float (s) | send time |
    | seq | int | rising sequence number per sender |
    | status | str | free-form health: "ok", "repair", "no-vision", ... |
    """

    sender: int
    team: int
    t: float
    seq: int
    status: str = "ok"


# ------------------------------------------------------------------ station -> agents
class _Table(_Message):
    """A message of rows, one per object: each column is a field with one entry per row (an
    array's first axis, a tuple's items), at most :data:`MAX_ROWS` rows, and a ``confidence``
    column lies in [0, 1]. The fields named in ``_HEADER`` are the table's own, not columns.
    Tuple columns given as lists or arrays are stored as tuples of Python values."""

    _HEADER: ClassVar[frozenset[str]] = frozenset()

    def __len__(self) -> int:
        return len(self.__dict__[_plan(type(self)).columns[0]])

    def _check(self) -> None:
        plan, fields = _plan(type(self)), self.__dict__
        lengths = list(map(len, plan.column_values(fields)))  # type: ignore[misc]
        n, columns = lengths[0], plan.columns
        if n > MAX_ROWS or lengths.count(n) != len(lengths):
            raise MessageError(
                f"{type(self).__name__}: columns of lengths "
                f"{dict(zip(columns, lengths, strict=True))}, "
                f"expected one length of at most {MAX_ROWS}"
            )
        if n and "confidence" in fields:
            confidence = fields["confidence"].tolist()
            if not 0.0 <= min(confidence) <= max(confidence) <= 1.0:
                raise MessageError(
                    f"{type(self).__name__}.confidence = {confidence}: must lie in [0, 1]"
                )

    def take(self, rows: Sequence[int]) -> Any:
        """The table of ``rows`` (indices, in that order), checked as construction checks it."""
        rows = list(rows)
        shapes, columns = self._ARRAYS, _plan(type(self)).columns
        return type(self)(
            **{k: getattr(self, k) for k in self._HEADER},
            **{
                k: getattr(self, k)[rows]
                if k in shapes
                else tuple(getattr(self, k)[i] for i in rows)
                for k in columns
            },
        )

    @classmethod
    def concat(cls, tables: Sequence[Any]) -> Any:
        """One table of every row of ``tables``, in order (of a table without header fields)."""
        shapes = cls._ARRAYS
        cols: dict[str, Any] = {}
        for k in _plan(cls).columns:
            parts = [getattr(t, k) for t in tables]
            if k in shapes:
                cols[k] = np.concatenate([np.reshape(a, (-1, *shapes[k][1:])) for a in parts])
            else:
                cols[k] = tuple(x for p in parts for x in p)
        return cls(**cols)


@dataclass(frozen=True)
class Opponents(_Table):
    """The fused, tracked opponents (and unknown obstacles), one row per track, most confident
    first.

    | column | type (unit) | meaning |
    |---|---|---|
    | track | tuple[int] | track id, stable while the track lives |
    | pos_fcs | float64 (k, 2) (m) | position, FCS |
    | vel_fcs | float64 (k, 2) (m/s) | velocity, FCS |
    | sigma | float64 (k,) (m) | 1-sigma position error |
    | confidence | float64 (k,) ([0, 1]) | decays with the age of its last sighting |
    """

    track: tuple[int, ...] = ()
    pos_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(0, 2))
    vel_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(0, 2))
    sigma: NDArray[np.float64] = field(default_factory=lambda: _zeros(0))
    confidence: NDArray[np.float64] = field(default_factory=lambda: _zeros(0))

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {
        "pos_fcs": (-1, 2),
        "vel_fcs": (-1, 2),
        "sigma": (-1,),
        "confidence": (-1,),
    }


@dataclass(frozen=True)
class Teammates(_Table):
    """The team's robots as the world model knows them (from their own pose reports), one row
    per robot, by robot id.

    | column | type (unit) | meaning |
    |---|---|---|
    | robot | tuple[int] | robot id |
    | pose_fcs | float64 (k, 3) (m, m, rad) | pose |
    | vel_fcs | float64 (k, 3) (m/s, rad/s) | velocity |
    | confidence | float64 (k,) ([0, 1]) | pose confidence times age decay |
    | ball_engaged | tuple[int] | kicker holding the ball, -1 none |
    | role | tuple[str] | its current role ("" unknown) |
    """

    robot: tuple[int, ...] = ()
    pose_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(0, 3))
    vel_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(0, 3))
    confidence: NDArray[np.float64] = field(default_factory=lambda: _zeros(0))
    ball_engaged: tuple[int, ...] = ()
    role: tuple[str, ...] = ()

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {
        "pose_fcs": (-1, 3),
        "vel_fcs": (-1, 3),
        "confidence": (-1,),
    }

    def row(self, robot: int) -> int:
        """The row of robot ``robot``, -1 if it is not in the table."""
        try:
            return self.robot.index(robot)
        except ValueError:
            return -1


@dataclass(frozen=True)
class WorldModel(_Message):
    """One team's belief about the world at time ``t``.

    | field | type (unit) | meaning |
    |---|---|---|
    | team | int | whose belief this is, 0 home / 1 away |
    | t | float (s) | time the model refers to |
    | ball_pos_fcs | float64 (2,) (m) | ball position |
    | ball_vel_fcs | float64 (2,) (m/s) | ball velocity |
    | ball_sigma | float (m) | 1-sigma ball position error |
    | ball_confidence | float ([0, 1]) | 0 when the ball is lost |
    | ball_owner | int | team in possession, 0 / 1, -1 loose or unknown |
    | teammates | Teammates | the team's robots, one row each, by robot id |
    | opponents | Opponents | tracked opponents, one row each |
    | play_state | str | one of :data:`PLAY_STATES`, "" if none yet |
    | source | str | "fused" (ground station) or "local" (a robot's own) |
    """

    team: int
    t: float
    ball_pos_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(2))
    ball_vel_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(2))
    ball_sigma: float = 1.0
    ball_confidence: float = 0.0
    ball_owner: int = -1
    teammates: Teammates = field(default_factory=Teammates)
    opponents: Opponents = field(default_factory=Opponents)
    play_state: str = ""
    source: str = "fused"

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"ball_pos_fcs": (2,), "ball_vel_fcs": (2,)}

    def _check(self) -> None:
        _unit(self, "ball_confidence")
        if self.play_state and self.play_state not in PLAY_STATES:
            raise MessageError(f"WorldModel.play_state = {self.play_state!r}: not a play state")


@dataclass(frozen=True)
class Assignment(_Message):
    """What the ground station asks of one robot for the next cycle: its row of
    :class:`Assignments` (``Assignments.of``), which is what travels.

    | field | type (unit) | meaning |
    |---|---|---|
    | robot | int | robot id |
    | t | float (s) | decision time |
    | role | str | role ("goalkeeper", "attacker", "supporter", "defender") |
    | behaviour | str | behaviour name (see ``strategy.behaviours.BEHAVIOURS``) |
    | target_fcs | float64 (3,) (m, m, rad) | target pose the behaviour chose |
    | aim_fcs | float64 (2,) (m) | point the behaviour aims the ball at (goal, teammate) |
    | kick_kicker | int | kicker lined up for a shot/pass: permission to kick; -1 none |
    | kick_speed | float (m/s) | ball speed of the kick, 0 for the kicker's maximum |
    | mark | int | opponent track id to mark, -1 none |
    """

    robot: int
    t: float
    role: str
    behaviour: str
    target_fcs: NDArray[np.float64]
    aim_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(2))
    kick_kicker: int = -1
    kick_speed: float = 0.0
    mark: int = -1

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"target_fcs": (3,), "aim_fcs": (2,)}

    def _check(self) -> None:
        if self.kick_speed < 0:
            raise MessageError(f"Assignment.kick_speed = {self.kick_speed}: must be >= 0")


@dataclass(frozen=True)
class Assignments(_Table):
    """Every robot's :class:`Assignment` of one station cycle, one row per robot: the station
    seals this once and sends the same frame to each robot, which reads its own row.

    | field | type (unit) | meaning |
    |---|---|---|
    | t | float (s) | decision time (the table's own, not a column) |
    | robot | tuple[int] | robot id |
    | role | tuple[str] | role |
    | behaviour | tuple[str] | behaviour name |
    | target_fcs | float64 (k, 3) (m, m, rad) | target pose |
    | aim_fcs | float64 (k, 2) (m) | aim point |
    | kick_kicker | tuple[int] | kicker allowed to kick, -1 none |
    | kick_speed | float64 (k,) (m/s), >= 0 | kick ball speed, 0 for the maximum |
    | mark | tuple[int] | opponent track id to mark, -1 none |

    Iterating it gives the rows as :class:`Assignment` messages, in row order.
    """

    t: float
    robot: tuple[int, ...] = ()
    role: tuple[str, ...] = ()
    behaviour: tuple[str, ...] = ()
    target_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(0, 3))
    aim_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(0, 2))
    kick_kicker: tuple[int, ...] = ()
    kick_speed: NDArray[np.float64] = field(default_factory=lambda: _zeros(0))
    mark: tuple[int, ...] = ()

    _HEADER: ClassVar[frozenset[str]] = frozenset({"t"})
    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {
        "target_fcs": (-1, 3),
        "aim_fcs": (-1, 2),
        "kick_speed": (-1,),
    }

    def _check(self) -> None:
        super()._check()
        speeds = self.kick_speed.tolist()
        if speeds and min(speeds) < 0:
            i = next(i for i, v in enumerate(speeds) if v < 0)
            raise MessageError(f"Assignments.kick_speed[{i}] = {speeds[i]}: must be >= 0")

    def __iter__(self) -> Iterator[Assignment]:
        return (self[i] for i in range(len(self)))

    def __getitem__(self, i: int) -> Assignment:
        """Row ``i`` as an :class:`Assignment` (its arrays are read-only views of the
        table's).

        The table was checked when it was built or decoded (its arrays frozen, finite and of
        their shapes, its kick speeds >= 0), so each row holds every invariant of an
        :class:`Assignment`: the row is filled in directly, not checked again (a robot reads
        its row every cycle)."""
        obj = object.__new__(Assignment)
        obj.__dict__.update(
            robot=self.robot[i],
            t=self.t,
            role=self.role[i],
            behaviour=self.behaviour[i],
            target_fcs=self.target_fcs[i],
            aim_fcs=self.aim_fcs[i],
            kick_kicker=self.kick_kicker[i],
            kick_speed=float(self.kick_speed[i]),
            mark=self.mark[i],
        )
        return obj

    def of(self, robot: int) -> Assignment | None:
        """Robot ``robot``'s assignment, None if the table has no row for it."""
        try:
            return self[self.robot.index(robot)]
        except ValueError:
            return None


@dataclass(frozen=True)
class GameState(_Message):
    """The referee's view of the game, as the station's refbox client keeps it.

    | field | type (unit) | meaning |
    |---|---|---|
    | t | float (s) | time of the state |
    | command | str | last RefBox command, one of :data:`REFEREE_COMMANDS` |
    | target_team | int | team the set piece is for, 0 / 1, -1 both or none |
    | phase | str | "pre_game", "first_half", "half_time", "second_half", "ended" |
    | score_home | int | goals of team 0 |
    | score_away | int | goals of team 1 |
    | time_remaining | float (s) | left in the current half |
    | command_t | float (s) | when ``command`` arrived |
    | ball_pos_fcs | float64 (2,) (m) | where a set piece is taken (referee's placement) |
    """

    t: float
    command: str = "STOP"
    target_team: int = -1
    phase: str = "pre_game"
    score_home: int = 0
    score_away: int = 0
    time_remaining: float = 0.0
    command_t: float = 0.0
    ball_pos_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(2))

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"ball_pos_fcs": (2,)}

    def _check(self) -> None:
        if self.command not in REFEREE_COMMANDS:
            raise MessageError(f"GameState.command = {self.command!r}: not a RefBox command")
        if self.target_team not in (-1, 0, 1):
            raise MessageError(f"GameState.target_team = {self.target_team}: must be -1, 0, 1")

    @property
    def running(self) -> bool:
        """True in open play (after START)."""
        return self.command == "START"


MESSAGE_TYPES: tuple[type, ...] = (
    Observation,
    Heartbeat,
    Opponents,
    Teammates,
    WorldModel,
    Assignments,
    GameState,
)

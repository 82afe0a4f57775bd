"""Wire schemas compiled from dataclass type hints: one encoder and one strict decoder per type.

``compile_dataclass(cls)`` reads the type hints of a frozen dataclass once and builds two
closures: ``encode(msg) -> msgpack-ready object`` and ``decode(obj) -> msg``. Supported field
types and the constraints of :func:`wire` are listed in ``net.codec``. The decoder checks every
value's msgpack type exactly (``bool`` is not an ``int``; an ``int`` is accepted for a ``float``),
every length, shape, range and declared finiteness, and raises :class:`CodecError` naming the
field path. Nesting is bounded at compile time: a type deeper than ``max_depth`` is refused, and
received data can never nest deeper than its schema without failing a type check.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import operator
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

INT64_MIN = -(2**63)
INT64_MAX = 2**63 - 1
MAX_DIM = 1 << 20  # largest array dimension accepted (items)
_DTYPES: dict[Any, np.dtype] = {
    np.float64: np.dtype("<f8"),
    np.float32: np.dtype("<f4"),
    np.int64: np.dtype("<i8"),
    np.int32: np.dtype("<i4"),
    np.bool_: np.dtype("?"),
}

_INT_LISTS = [[int] * n for n in range(9)]
Enc = Callable[[Any], Any]
Dec = Callable[[Any], Any]


class CodecError(ValueError):
    """A message could not be encoded or decoded.

    Attributes:
        reason: short machine-readable code (``"truncated"``, ``"oversized"``, ``"malformed"``,
            ``"unknown_type"``, ``"bad_version"``, ``"schema"``, ``"not_finite"``,
            ``"out_of_range"``, ``"too_deep"``, ``"unregistered"``, ``"bad_type_hint"``).
        path: dotted path to the offending field, e.g. ``"WorldModel.opponents[0].pos_fcs"``.
    """

    def __init__(self, reason: str, message: str, path: str = "") -> None:
        super().__init__(f"{reason}: {message}" + (f" (at {path})" if path else ""))
        self.reason = reason
        self.path = path


def wire(
    *,
    shape: tuple[int, ...] | None = None,
    finite: bool = False,
    min: float | None = None,
    max: float | None = None,
    max_len: int | None = None,
) -> dict[str, Any]:
    """Field metadata for :func:`dataclasses.field` declaring wire constraints.

    Args:
        shape: array shape, ``-1`` for any length on an axis.
        finite: reject NaN and infinities (floats and float arrays).
        min: smallest allowed value (inclusive), numbers and arrays.
        max: largest allowed value (inclusive), numbers and arrays.
        max_len: longest string, sequence or map.

    Example: ``pos_fcs: NDArray[np.float64] = field(metadata=wire(shape=(2,), finite=True))``.
    """
    return {"wire": {"shape": shape, "finite": finite, "min": min, "max": max, "max_len": max_len}}


@dataclass(frozen=True)
class Constraint:
    """The declared constraints of one field (see :func:`wire`)."""

    shape: tuple[int, ...] | None = None
    finite: bool = False
    min: float | None = None
    max: float | None = None
    max_len: int | None = None

    def check_number(self, x: float, path: str) -> None:
        """Raise CodecError if the scalar ``x`` breaks finiteness or range."""
        if self.finite and not math.isfinite(x):
            raise CodecError("not_finite", f"{x!r} is not finite", path)
        if self.min is not None and not x >= self.min:
            raise CodecError("out_of_range", f"{x!r} < {self.min}", path)
        if self.max is not None and not x <= self.max:
            raise CodecError("out_of_range", f"{x!r} > {self.max}", path)

    def check_array(self, a: np.ndarray, path: str) -> None:
        """Raise CodecError if ``a`` breaks shape, finiteness or range."""
        if self.shape is not None and (
            len(self.shape) != a.ndim
            or any(s not in (-1, n) for s, n in zip(self.shape, a.shape, strict=True))
        ):
            raise CodecError("schema", f"shape {a.shape} does not match {self.shape}", path)
        if self.finite and a.dtype.kind == "f" and not np.isfinite(a).all():
            raise CodecError("not_finite", "array holds NaN or inf", path)
        if a.size and self.min is not None and not (a >= self.min).all():
            raise CodecError("out_of_range", f"array value < {self.min}", path)
        if a.size and self.max is not None and not (a <= self.max).all():
            raise CodecError("out_of_range", f"array value > {self.max}", path)


def _schema_err(path: str, want: str, v: Any) -> CodecError:
    return CodecError("schema", f"expected {want}, got {type(v).__name__}", path)


def _compile_scalar(hint: Any, c: Constraint, path: str) -> tuple[Enc, Dec] | None:
    if hint is bool:

        def dec_bool(v: Any) -> bool:
            if type(v) is not bool:
                raise _schema_err(path, "a bool", v)
            return v

        return bool, dec_bool
    if hint is int:
        plain = c.min is None and c.max is None

        def dec_int(v: Any) -> int:
            if type(v) is not int:
                raise _schema_err(path, "an int", v)
            if not INT64_MIN <= v <= INT64_MAX:
                raise CodecError("out_of_range", "int outside int64", path)
            if not plain:
                c.check_number(v, path)
            return v

        return int, dec_int
    if hint is float:
        plain = not c.finite and c.min is None and c.max is None

        def dec_float(v: Any) -> float:
            t = type(v)
            if t is float:
                x = v
            elif t is int:
                x = float(v)
            else:
                raise _schema_err(path, "a number", v)
            if not plain:
                c.check_number(x, path)
            return x

        return float, dec_float
    if hint is str:
        n = c.max_len

        def dec_str(v: Any) -> str:
            if type(v) is not str:
                raise _schema_err(path, "a str", v)
            if n is not None and len(v) > n:
                raise CodecError("oversized", f"string of {len(v)} > {n}", path)
            return v

        return str, dec_str
    if hint is None or hint is type(None):

        def dec_none(v: Any) -> None:
            if v is not None:
                raise _schema_err(path, "nil", v)

        return (lambda v: None), dec_none
    return None


def _compile_array(dtype: np.dtype, c: Constraint, path: str) -> tuple[Enc, Dec]:
    kind, size = dtype.kind, dtype.itemsize
    native = dtype.newbyteorder("=")

    plain = not c.finite and c.min is None and c.max is None and kind != "b"
    fixed = list(c.shape) if c.shape is not None and -1 not in c.shape else None
    unconstrained = c == Constraint()

    def enc(v: Any) -> Any:
        # Nothing declared and already of the wire's dtype: send its bytes. ``tobytes`` is C
        # order for any layout, the dtype test is an identity test first (NumPy's builtin
        # dtypes are singletons) and msgpack packs the shape tuple as an array. A station
        # seals some forty arrays per cycle.
        if unconstrained and type(v) is np.ndarray and (v.dtype is dtype or v.dtype == dtype):
            return [v.shape, v.tobytes()]
        a = np.asarray(v)
        if a.dtype.kind != kind and not (kind == "f" and a.dtype.kind in "iu"):
            raise CodecError("schema", f"array dtype {a.dtype}, want {dtype}", path)
        a = np.ascontiguousarray(a, dtype=dtype)
        c.check_array(a, path)
        return [list(a.shape), a.tobytes()]

    # Nothing to convert or check once the data is shaped: the vector fast path returns it.
    trivial = unconstrained and dtype.isnative and kind != "b"

    def finish(a: np.ndarray, exact: bool) -> np.ndarray:
        if not dtype.isnative:
            a = a.astype(native)
            a.setflags(write=False)  # decoded arrays are read-only, copies too
        if kind == "b" and a.size and a.view(np.uint8).max() > 1:
            raise CodecError("schema", "bool array holds bytes other than 0/1", path)
        if unconstrained or (plain and exact):
            return a  # nothing (more) declared to check
        c.check_array(a, path)
        return a

    def dec(v: Any) -> np.ndarray:
        if type(v) is not list or len(v) != 2:
            raise CodecError("schema", "array must be [shape, bin]", path)
        shape, data = v
        if type(data) is not bytes:
            raise CodecError("schema", "array data must be bin", path)
        if type(shape) is list and len(shape) == 1 and type(shape[0]) is int:
            # A vector, most arrays on the wire: the byte count stands for the general checks
            # below (a negative length cannot match it, and MAX_DIM is checked).
            n = shape[0]
            if n * size == len(data) and n <= MAX_DIM:
                a = np.frombuffer(data, dtype)  # read-only view: frozen data
                return a if trivial else finish(a, shape == fixed)
        elif type(shape) is list and len(shape) == 2:
            # A matrix (a covariance, rows of sightings): as short, with the same checks.
            r, c = shape
            if (type(r) is int and type(c) is int and 0 <= r <= MAX_DIM and 0 <= c <= MAX_DIM
                    and r * c * size == len(data)):  # fmt: skip
                a = np.ndarray((r, c), dtype, data)  # read-only view (half frombuffer's
                return a if trivial else finish(a, shape == fixed)  # + reshape's cost)
        if type(shape) is not list or len(shape) > 8:
            raise CodecError("schema", f"bad array shape {shape!r}", path)
        types_ok = list(map(type, shape)) == _INT_LISTS[len(shape)]
        if not types_ok or (shape and not 0 <= min(shape) <= max(shape) <= MAX_DIM):
            raise CodecError("schema", f"bad array shape {shape!r}", path)
        if math.prod(shape) * size != len(data):
            raise CodecError("schema", f"{len(data)} data bytes for shape {shape}", path)
        try:
            a = np.frombuffer(data, dtype=dtype).reshape(shape)  # read-only view: frozen data
        except ValueError as e:  # e.g. zero-size arrays with absurd dimensions
            raise CodecError("schema", f"cannot shape data as {shape}: {e}", path) from None
        return finish(a, shape == fixed)

    return enc, dec


def compile_type(
    hint: Any, c: Constraint, path: str, depth: int, max_depth: int
) -> tuple[Enc, Dec]:
    """Encoder and decoder of one type hint (recursively).

    Raises:
        CodecError: ``bad_type_hint`` for an unsupported type, ``too_deep`` past ``max_depth``.
    """
    if depth > max_depth:
        raise CodecError("too_deep", f"type nests deeper than {max_depth}", path)
    scalar = _compile_scalar(hint, c, path)
    if scalar is not None:
        return scalar
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        if len(rest) != 1 or len(args) != 2:
            raise CodecError("bad_type_hint", f"only 'X | None' unions are supported: {hint}", path)
        e1, d1 = compile_type(rest[0], c, path, depth, max_depth)
        return (lambda v: None if v is None else e1(v)), (lambda v: None if v is None else d1(v))
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return _compile_enum(hint, path)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return compile_dataclass(hint, path, depth + 1, max_depth)
    if hint is np.ndarray or origin is np.ndarray:
        dtype = np.dtype("<f8")
        if len(args) == 2 and typing.get_args(args[1]):
            scalar_t = typing.get_args(args[1])[0]
            if scalar_t not in _DTYPES:
                raise CodecError("bad_type_hint", f"unsupported array dtype {scalar_t}", path)
            dtype = _DTYPES[scalar_t]
        return _compile_array(dtype, c, path)
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        return _compile_seq(args[0], c, path, depth, max_depth, tuple)
    if origin is list:
        return _compile_seq(args[0], c, path, depth, max_depth, list)
    if origin is tuple:
        return _compile_fixed_tuple(args, path, depth, max_depth)
    if origin is dict:
        return _compile_dict(args, c, path, depth, max_depth)
    raise CodecError("bad_type_hint", f"unsupported field type {hint!r}", path)


def _compile_enum(cls: type[enum.Enum], path: str) -> tuple[Enc, Dec]:
    def dec(v: Any) -> enum.Enum:
        if type(v) not in (int, str):
            raise _schema_err(path, "an enum value", v)
        try:
            return cls(v)
        except ValueError:
            raise CodecError("schema", f"{v!r} is not a {cls.__name__}", path) from None

    return (lambda v: cls(v).value), dec


def _compile_seq(
    item: Any, c: Constraint, path: str, depth: int, max_depth: int, kind: type
) -> tuple[Enc, Dec]:
    ie, idec = compile_type(item, Constraint(), path + "[]", depth + 1, max_depth)
    n = c.max_len

    def dec(v: Any) -> Any:
        if type(v) is not list:
            raise _schema_err(path, "an array", v)
        if n is not None and len(v) > n:
            raise CodecError("oversized", f"{len(v)} items > {n}", path)
        return tuple(map(idec, v)) if kind is tuple else list(map(idec, v))

    return (lambda v: list(map(ie, v))), dec


def _compile_fixed_tuple(args: tuple, path: str, depth: int, max_depth: int) -> tuple[Enc, Dec]:
    parts = [
        compile_type(a, Constraint(), f"{path}[{i}]", depth + 1, max_depth)
        for i, a in enumerate(args)
    ]
    encs, decs, n = [p[0] for p in parts], [p[1] for p in parts], len(parts)

    def enc(v: Any) -> list:
        if len(v) != n:
            raise CodecError("schema", f"expected {n} items, got {len(v)}", path)
        return [e(x) for e, x in zip(encs, v, strict=True)]

    def dec(v: Any) -> tuple:
        if type(v) is not list or len(v) != n:
            raise CodecError("schema", f"expected an array of {n} items", path)
        return tuple(d(x) for d, x in zip(decs, v, strict=True))

    return enc, dec


def _compile_dict(
    args: tuple, c: Constraint, path: str, depth: int, max_depth: int
) -> tuple[Enc, Dec]:
    key_t = args[0]
    if key_t not in (str, int):
        raise CodecError("bad_type_hint", "dict keys must be str or int", path)
    ve, vd = compile_type(args[1], Constraint(), path + "{}", depth + 1, max_depth)
    n = c.max_len

    def dec(v: Any) -> dict:
        if type(v) is not dict:
            raise _schema_err(path, "a map", v)
        if n is not None and len(v) > n:
            raise CodecError("oversized", f"{len(v)} pairs > {n}", path)
        if any(type(k) is not key_t for k in v):
            raise CodecError("schema", f"map keys must be {key_t.__name__}", path)
        return {k: vd(x) for k, x in v.items()}

    return (lambda v: {k: ve(x) for k, x in v.items()}), dec


def compile_dataclass(cls: type, path: str, depth: int, max_depth: int) -> tuple[Enc, Dec]:
    """Encoder and decoder of a dataclass: an msgpack array of its init fields, in order."""
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init]
    names = tuple(f.name for f in fields)
    parts = [
        compile_type(
            hints[f.name],
            Constraint(**f.metadata.get("wire", {})),
            f"{path}.{f.name}",
            depth,
            max_depth,
        )
        for f in fields
    ]
    encs, decs, n = [p[0] for p in parts], [p[1] for p in parts], len(parts)
    keywords = any(f.kw_only for f in fields)
    # A type may build itself from its decoded values, in field order (``net.messages`` does,
    # to skip the copies its constructor makes); it must check them as its constructor would.
    hook = getattr(cls, "__wire_build__", None)

    def build(v: list) -> Any:
        values = list(map(operator.call, decs, v))  # same lengths; map: no comprehension frame
        if hook is not None:
            return hook(values)
        return cls(**dict(zip(names, values, strict=True))) if keywords else cls(*values)

    # All fields in one call (attrgetter of one name returns the value, not a tuple).
    values_of = (
        operator.attrgetter(*names) if n > 1 else (lambda v: tuple(getattr(v, k) for k in names))
    )

    def enc(v: Any) -> list:
        if type(v) is not cls:
            raise CodecError("schema", f"expected {cls.__name__}, got {type(v).__name__}", path)
        return list(map(operator.call, encs, values_of(v)))  # same length

    def dec(v: Any) -> Any:
        if type(v) is not list or len(v) != n:
            raise CodecError("schema", f"expected an array of {n} fields", path)
        try:
            return build(v)  # lengths checked above
        except CodecError:
            raise
        except (ValueError, TypeError) as e:  # the dataclass's own __post_init__ checks
            raise CodecError("schema", f"rejected by {cls.__name__}: {e}", path) from None

    return enc, dec

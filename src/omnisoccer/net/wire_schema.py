"""Wire schemas compiled from dataclass type hints: one encoder and one strict decoder per type.

``compile_dataclass(cls)`` reads the type hints of a frozen dataclass once and generates two
functions: ``encode(msg) -> msgpack-ready object`` and ``decode(obj) -> msg``. Supported field
types and the constraints of :func:`wire` are listed in ``net.codec``. The decoder checks every
value's msgpack type exactly (``bool`` is not an ``int``; an ``int`` is accepted for a ``float``),
every length, shape, range and declared finiteness, and raises :class:`CodecError` naming the
field path. Nesting is bounded at compile time: a type deeper than ``max_depth`` is refused, and
received data can never nest deeper than its schema without failing a type check.

The two functions are written as Python source and ``exec``'d once per type, as ``dataclasses``
writes ``__init__``: the decoder unpacks the field array into one local per field and checks
each in turn, straight-line, a scalar's checks written out in place and any other field by a
call of its own decoder (arrays, enums, maps and fixed tuples are closures; nested dataclasses
and sequences are generated too, a sequence of scalars as one loop). The text of each is its
``source`` attribute, e.g. ``print(codec.types()[0].decode.source)``. Nothing but identifiers
made here and the ``repr`` of constants enters the text; field names are checked to be
identifiers.
"""

from __future__ import annotations

import dataclasses
import enum
import keyword
import math
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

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


class _Source:
    """The namespace of generated functions, and their making.

    Only identifiers made here (``f_`` + a field name checked with ``str.isidentifier``,
    ``_`` + a stem and a number, builtins' names) and ``repr`` of constants enter the text;
    any other value the code needs is bound to a fresh name of its namespace."""

    def __init__(self) -> None:
        self.ns: dict[str, Any] = {
            "CodecError": CodecError,
            "_schema_err": _schema_err,
            "_isfinite": math.isfinite,
        }

    def bind(self, value: Any, stem: str) -> str:
        """A fresh global name of the generated code for ``value``."""
        name = f"_{stem}{len(self.ns)}"
        self.ns[name] = value
        return name

    def const(self, value: Any) -> str:
        """Source text of a constant: its ``repr`` if that is a literal, else a bound name."""
        if type(value) in (bool, int, str, type(None)) or (
            type(value) is float and math.isfinite(value)
        ):
            return repr(value)
        return self.bind(value, "k")

    def function(self, name: str, arg: str, body: list[str]) -> Callable[[Any], Any]:
        """The function ``def name(arg): body`` (its text kept as its ``source``)."""
        text = "\n".join([f"def {name}({arg}):", *(f"    {line}" for line in body)]) + "\n"
        exec(compile(text, f"<wire_schema {name}>", "exec"), self.ns)
        fn = self.ns.pop(name)
        fn.source = text
        return fn


class _Inline(NamedTuple):
    """Statements checking one local variable in place, and whether they may replace its
    value (an ``int`` received for a ``float`` becomes a ``float``)."""

    lines: list[str]
    converts: bool


_SCALARS = (bool, int, float, str)


def _nil(v: Any) -> None:
    return None


def _scalar_enc(hint: Any) -> Enc | None:
    """The encoder of a scalar hint: its builtin (``bool``, ``int``, ``float``, ``str``) or,
    for None, one that gives nil; None for any other hint."""
    if hint is None or hint is type(None):
        return _nil
    return next((t for t in _SCALARS if hint is t), None)


def _indent(lines: list[str]) -> list[str]:
    return [f"    {line}" for line in lines]


def _inline(hint: Any, c: Constraint, x: str, path: str, src: _Source) -> _Inline | None:
    """The checks of a scalar hint (``bool``, ``int``, ``float``, ``str``, ``None``, or one
    of them ``| None``) on the local ``x``, with the constraints ``c``; None for any other."""
    p = repr(path)
    if hint is bool:
        return _Inline(
            [f"if type({x}) is not bool:", f"    raise _schema_err({p}, 'a bool', {x})"], False
        )
    if hint is int:
        lines = [
            f"if type({x}) is not int:",
            f"    raise _schema_err({p}, 'an int', {x})",
            f"if not {INT64_MIN!r} <= {x} <= {INT64_MAX!r}:",
            f"    raise CodecError('out_of_range', 'int outside int64', {p})",
        ]
        # An int is always finite: only the range is checked.
        return _Inline(lines + _range_lines(c, x, p, src), False)
    if hint is float:
        lines = [
            f"if type({x}) is not float:",
            f"    if type({x}) is not int:",
            f"        raise _schema_err({p}, 'a number', {x})",
            f"    {x} = float({x})",
        ]
        if c.finite:
            text = "' is not finite'"
            lines += [
                f"if not _isfinite({x}):",
                f"    raise CodecError('not_finite', repr({x}) + {text}, {p})",
            ]
        return _Inline(lines + _range_lines(c, x, p, src), True)
    if hint is str:
        lines = [f"if type({x}) is not str:", f"    raise _schema_err({p}, 'a str', {x})"]
        if c.max_len is not None:
            n, text = src.const(c.max_len), repr(f" > {c.max_len}")
            got = f"'string of ' + str(len({x}))"
            lines += [
                f"if len({x}) > {n}:",
                f"    raise CodecError('oversized', {got} + {text}, {p})",
            ]
        return _Inline(lines, False)
    if hint is None or hint is type(None):
        return _Inline([f"if {x} is not None:", f"    raise _schema_err({p}, 'nil', {x})"], False)
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType) and len(args) == 2:
        rest = [a for a in args if a is not type(None)]
        inner = _inline(rest[0], c, x, path, src) if len(rest) == 1 else None
        if inner is not None:
            return _Inline([f"if {x} is not None:", *_indent(inner.lines)], inner.converts)
    return None


def _range_lines(c: Constraint, x: str, p: str, src: _Source) -> list[str]:
    """The checks of ``c.min`` and ``c.max`` on the number ``x``."""
    lines = []
    for bound, op, broken in ((c.min, ">=", "<"), (c.max, "<=", ">")):
        if bound is not None:
            text = repr(f" {broken} {bound}")
            lines += [
                f"if not {x} {op} {src.const(bound)}:",
                f"    raise CodecError('out_of_range', repr({x}) + {text}, {p})",
            ]
    return lines


def _check_depth(path: str, depth: int, max_depth: int) -> None:
    if depth > max_depth:
        raise CodecError("too_deep", f"type nests deeper than {max_depth}", path)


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
            if (
                type(r) is int
                and type(c) is int
                and 0 <= r <= MAX_DIM
                and 0 <= c <= MAX_DIM
                and r * c * size == len(data)
            ):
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
    _check_depth(path, depth, max_depth)
    src = _Source()
    checks = _inline(hint, c, "v", path, src)
    if checks is not None:  # a scalar, or a scalar | None, on its own (not a field)
        dec = src.function("decode", "v", [*checks.lines, "return v"])
        enc = _scalar_enc(hint)
        if enc is None:  # X | None
            e1 = _scalar_enc(next(a for a in typing.get_args(hint) if a is not type(None)))
            enc = lambda v: None if v is None else e1(v)  # noqa: E731
        return enc, dec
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
    src, p, make = _Source(), repr(path), kind.__name__
    body = ["if type(v) is not list:", f"    raise _schema_err({p}, 'an array', v)"]
    if c.max_len is not None:
        n, text = src.const(c.max_len), repr(f" items > {c.max_len}")
        body += [
            f"if len(v) > {n}:",
            f"    raise CodecError('oversized', str(len(v)) + {text}, {p})",
        ]
    checks = _inline(item, Constraint(), "x", path + "[]", src)  # items: no constraints
    if checks is None:
        body.append(f"return {make}(map({src.bind(idec, 'd')}, v))")
    elif checks.converts:
        body += [
            "out = []",
            "for x in v:",
            *_indent(checks.lines),
            "    out.append(x)",
            f"return {make}(out)",
        ]
    else:  # checked, returned as received
        body += ["for x in v:", *_indent(checks.lines), f"return {make}(v)"]
    return (lambda v: list(map(ie, v))), src.function("decode_seq", "v", body)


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


def _shaped(cls: type, hints: dict[str, Any], names: list[str], path: str) -> str:
    """The expression a generated decoder hands ``__wire_build__`` as ``arrays``: the arrays
    whose shapes ``cls`` declares in ``__wire_shapes__``, in field order, if each has its
    shape, else None (``()`` if it declares none, None if it has no ``__wire_shapes__``).

    Raises:
        CodecError: ``bad_type_hint`` if a shape is not a tuple of ints (``-1`` first: any
            number of rows) or names a field that is not an array.
    """
    shapes = getattr(cls, "__wire_shapes__", None)
    if shapes is None:
        return "None"
    unknown = sorted(shapes.keys() - set(names))
    if unknown:
        raise CodecError("bad_type_hint", f"shapes of fields it does not have: {unknown}", path)
    arrays, tests = [], []
    for name in (k for k in names if k in shapes):
        shape, hint, x = shapes[name], hints[name], f"f_{name}"
        if hint is not np.ndarray and typing.get_origin(hint) is not np.ndarray:
            raise CodecError("bad_type_hint", f"{name} has a shape but is not an array", path)
        if (
            type(shape) is not tuple
            or not all(type(k) is int for k in shape)
            or min(shape[1:], default=0) < 0
            or min(shape[:1], default=0) < -1
        ):
            raise CodecError("bad_type_hint", f"{name}: bad shape {shape!r}", path)
        if not shape or shape[0] != -1:
            tests.append(f"{x}.shape == {shape!r}")
        else:  # any number of rows
            tests += [
                f"{x}.ndim == {len(shape)!r}",
                *(f"{x}.shape[{k!r}] == {shape[k]!r}" for k in range(1, len(shape))),
            ]
        arrays.append(x)
    if not arrays:
        return "()"
    both = f"({arrays[0]},)" if len(arrays) == 1 else f"({', '.join(arrays)})"
    return f"{both} if {' and '.join(tests)} else None"


def compile_dataclass(cls: type, path: str, depth: int, max_depth: int) -> tuple[Enc, Dec]:
    """Encoder and decoder of a dataclass: an msgpack array of its init fields, in order.

    Both are generated, one function each (their text is their ``source`` attribute): the
    decoder unpacks the array into one local per field and checks each in turn, a scalar's
    checks written out in place, any other field by a call of its own decoder; the encoder
    builds the list in one expression. A decoded dataclass is built by its constructor, or
    by its ``__wire_build__(fields, arrays)`` if it has one, with the shapes its
    ``__wire_shapes__`` declares compared first (see ``net.codec``).

    Raises:
        CodecError: ``bad_type_hint`` for an unsupported field type or a bad
            ``__wire_shapes__``, ``too_deep`` past ``max_depth``.
    """
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init]
    for f in fields:
        if not f.name.isidentifier() or keyword.iskeyword(f.name):
            raise CodecError("bad_type_hint", f"field name {f.name!r}", path)
    dsrc, esrc = _Source(), _Source()
    checks, items = [], []
    for f in fields:
        hint, fpath, x, attr = hints[f.name], f"{path}.{f.name}", f"f_{f.name}", f"msg.{f.name}"
        c = Constraint(**f.metadata.get("wire", {}))
        _check_depth(fpath, depth, max_depth)
        inline = _inline(hint, c, x, fpath, dsrc)
        scalar = _scalar_enc(hint)
        if inline is not None and scalar is not None:  # checked in place, encoded by a builtin
            checks += inline.lines
            items.append("None" if scalar is _nil else f"{scalar.__name__}({attr})")
            continue
        enc, dec = compile_type(hint, c, fpath, depth, max_depth)
        # X | None (X a scalar) is checked in place too; anything else by its decoder.
        checks += inline.lines if inline is not None else [f"{x} = {dsrc.bind(dec, 'd')}({x})"]
        items.append(f"{esrc.bind(enc, 'e')}({attr})")
    p, n = repr(path), len(fields)
    name = cls.__name__ if cls.__name__.isidentifier() else "dataclass"
    values = ", ".join(f"f_{f.name}" for f in fields)
    # A type may build itself from its decoded fields (``net.messages`` does, to skip the
    # copies its constructor makes); it must check them as its constructor would.
    hook = getattr(cls, "__wire_build__", None)
    if hook is not None:
        by_name = ", ".join(f"{f.name!r}: f_{f.name}" for f in fields)
        shaped = _shaped(cls, hints, [f.name for f in fields], path)
        checks.append(f"arrays = {shaped}")
        build = f"{dsrc.bind(hook, 'build')}({{{by_name}}}, arrays)"
    elif any(f.kw_only for f in fields):
        build = f"{dsrc.bind(cls, 'cls')}({', '.join(f'{f.name}=f_{f.name}' for f in fields)})"
    else:
        build = f"{dsrc.bind(cls, 'cls')}({values})"
    wrong = repr(f"expected an array of {n} fields")
    rejected = repr(f"rejected by {cls.__name__}: ")
    decode = dsrc.function(
        f"decode_{name}",
        "v",
        [
            f"if type(v) is not list or len(v) != {n!r}:",
            f"    raise CodecError('schema', {wrong}, {p})",
            *([f"{values}{',' if n == 1 else ''} = v"] if n else []),
            "try:",
            *_indent(checks),
            f"    return {build}",
            "except CodecError:",
            "    raise",
            "except (ValueError, TypeError) as e:  # the dataclass's own checks",
            f"    raise CodecError('schema', {rejected} + str(e), {p}) from None",
        ],
    )
    expected = repr(f"expected {cls.__name__}, got ")
    encode = esrc.function(
        f"encode_{name}",
        "msg",
        [
            f"if type(msg) is not {esrc.bind(cls, 'cls')}:",
            f"    raise CodecError('schema', {expected} + type(msg).__name__, {p})",
            f"return [{', '.join(items)}]",
        ],
    )
    return encode, decode

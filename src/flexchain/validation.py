"""The one validation layer: every constructor, the TOML spec and the model API check their
inputs here (internal).

Each check returns the value converted (a ``float``, an ``int``, a NumPy array) or raises
:class:`~flexchain.errors.SpecError` naming the field, the value and the valid range. A number is
a real number: ``bool`` (``True`` is 1 to Python), ``str`` (``"1"``), ``complex`` and ``None``
are refused everywhere, NumPy scalars are accepted. A positive quantity is also a normal float64
(at least :data:`TINY`): a subnormal mass, stiffness or length loses its precision and turns the
eigen solvers downstream into NaN. Derived quantities (masses, inertias, rigidities, stiffnesses)
are checked with :func:`derived` and :func:`finite_product`, naming the input to blame.
"""

from __future__ import annotations

import math
import numbers
import os
import reprlib
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexchain.errors import InputShapeError, SpecError

#: The smallest normal float64, 2.2250738585072014e-308.
TINY = sys.float_info.min
#: Relative tolerance of the triangle inequality of an inertia tensor, relative to its largest
#: principal moment: a thin disc (m r²/4, m r²/4, m r²/2) copied from a datasheet with three
#: significant digits, (1.23e-4, 1.23e-4, 2.47e-4), breaks it by 0.4 %.
INERTIA_RTOL = 1e-2
#: Largest float that is an exact integer count (2**53).
_MAX_EXACT_INT = 2**53
_NORMAL = f"a normal float64, >= {TINY!r}"


def real(field: str, value: Any, valid: str = "a finite number") -> float:
    """Return ``value`` as a float, or raise :class:`SpecError` unless it is a finite real number.

    ``bool``, ``str``, ``complex`` and ``None`` are refused (``valid`` is the range quoted).
    """
    x = _real(field, value, valid)
    if not math.isfinite(x):
        raise SpecError(field, value, valid)
    return x


def positive(field: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`SpecError` unless it is finite and > 0
    (and not subnormal: at least :data:`TINY`)."""
    x = _real(field, value, "a finite number > 0")
    if not (math.isfinite(x) and x > 0.0):
        raise SpecError(field, value, "a finite number > 0")
    if x < TINY:
        raise SpecError(field, value, f"a finite number > 0 and {_NORMAL}")
    return x


def non_negative(field: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`SpecError` unless it is finite and >= 0.

    A subnormal value (below :data:`TINY`) is returned as 0.0: it is zero to the precision of
    any sum it enters, and would otherwise pass for a positive mass or inertia where it is none.
    """
    x = _real(field, value, "a finite number >= 0")
    if not (math.isfinite(x) and x >= 0.0):
        raise SpecError(field, value, "a finite number >= 0")
    return x if x >= TINY else 0.0


def in_open_interval(field: str, value: Any, lo: float, hi: float) -> float:
    """Return ``value`` as a float, or raise unless ``lo < value < hi``."""
    valid = f"a number in ({lo}, {hi})"
    x = _real(field, value, valid)
    if not (lo < x < hi):
        raise SpecError(field, value, valid)
    return x


def positive_int(field: str, value: Any, maximum: int | None = None) -> int:
    """Return ``value`` as an int, or raise unless it is an integer >= 1 (and <= maximum).

    A float is accepted only when it is a whole number an integer count can be (at most 2**53):
    ``1e308`` is refused, as is ``True``.
    """
    valid = "an integer >= 1" if maximum is None else f"an integer in [1, {maximum}]"
    if isinstance(value, (bool, np.bool_)):
        raise SpecError(field, value, valid)
    if isinstance(value, numbers.Integral):
        n = int(value)
    elif isinstance(value, numbers.Real):
        x = _real(field, value, valid)
        if not (math.isfinite(x) and x.is_integer() and abs(x) <= _MAX_EXACT_INT):
            raise SpecError(field, value, valid)
        n = int(x)
    else:
        raise SpecError(field, value, valid)
    if n < 1 or (maximum is not None and n > maximum):
        raise SpecError(field, value, valid)
    return n


def boolean(field: str, value: Any) -> bool:
    """Return ``value`` as a bool, or raise :class:`SpecError` unless it is a real boolean.

    Strings such as ``"no"`` are refused: ``bool("no")`` is ``True``, which would silently switch
    on what the caller meant to switch off.
    """
    if value is True or value is False:
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    raise SpecError(field, value, "True or False (a bool)")


def choice(field: str, value: Any, options: Sequence[str]) -> str:
    """Return ``value`` or raise :class:`SpecError` unless it is one of the strings ``options``."""
    if not isinstance(value, str) or value not in options:
        raise SpecError(field, value, "one of " + ", ".join(map(repr, options)))
    return value


def reals(field: str, value: Any, shapes: Sequence[tuple[int, ...]], valid: str) -> np.ndarray:
    """``value`` as a float64 array of one of ``shapes``, or :class:`SpecError` naming ``field``.

    Every entry must be a finite real number (no ``bool``, ``str`` or ``None``); a NumPy array
    must have an integer or float dtype. Nested sequences are read only as deep and as long as
    the largest shape, so a hostile nesting costs nothing.
    """
    depth = max(len(s) for s in shapes)
    sizes = tuple(max(s[i] for s in shapes if len(s) > i) for i in range(depth))
    try:
        a = real_numbers(field, value, "", sizes)
    except InputShapeError:
        raise SpecError(field, value, valid) from None
    if a.shape not in [tuple(s) for s in shapes] or not np.isfinite(a).all():
        raise SpecError(field, value, valid)
    return a


def derived(field: str, value: Any, quantity: float, what: str, zero: bool = False) -> float:
    """Return ``quantity`` (derived from ``value`` of ``field``), or raise :class:`SpecError`
    naming ``field`` unless it is a finite normal float64 > 0 (or exactly 0 when ``zero``).

    ``what`` names the quantity with its unit, e.g. ``"the mass ρ·A·L (kg)"``.
    """
    q = float(quantity)
    if math.isfinite(q) and (q >= TINY or (zero and q == 0.0)):
        return q
    if math.isnan(q) or q > 0.0:
        ok = "finite" if not 0.0 < q < TINY else f"{_NORMAL} (not subnormal)"
    else:
        ok = f"> 0 and {_NORMAL}"
    ok = ("0 or " if zero else "") + ok
    raise SpecError(field, value, f"a value for which {what} is {ok} (got {q!r})")


def finite_product(field: str, value: Any, quantity: float, what: str) -> float:
    """Return ``quantity`` (derived from ``value`` of ``field``), or raise :class:`SpecError`
    naming ``field`` unless it is finite: an upper bound where a product would overflow."""
    q = float(quantity)
    if not math.isfinite(q):
        raise SpecError(field, value, f"a value for which {what} is finite (got {q!r})")
    return q


def inertia_tensor(field: str, value: Any) -> tuple[float, float, float, float, float, float]:
    """An inertia about a centre of mass as (Ixx, Iyy, Izz, Ixy, Ixz, Iyz), kg·m², or
    :class:`SpecError` naming ``field``.

    ``value`` is three principal moments, six entries or a 3×3 matrix. It must be that of some
    mass distribution: symmetric, with finite entries (subnormal ones count as 0) and positive
    semi-definite second moments ``tr(I)/2 − I``, which is every principal moment at most the
    sum of the other two (Ixx + Iyy >= Izz in every frame) and implies I positive semi-definite.
    The triangle inequality allows a round-off of :data:`INERTIA_RTOL` times the largest entry.
    """
    valid = ("3 principal values, 6 values (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) or a 3x3 matrix, "
             "symmetric positive semi-definite, kg·m²")
    a = reals(field, value, ((3,), (6,), (3, 3)), valid)
    if a.shape == (3,):
        m = np.diag(a)
    elif a.shape == (6,):
        m = np.array([[a[0], a[3], a[4]], [a[3], a[1], a[5]], [a[4], a[5], a[2]]])
    else:
        m = a
    scale = float(abs(m).max())
    if float(abs(m - m.T).max()) > 1e-15 + 1e-12 * scale:
        raise SpecError(field, value, valid)
    m = np.where(abs(m) < TINY, 0.0, m)        # subnormal entries are zero (see non_negative)
    if scale == 0.0:
        return (0.0,) * 6
    unit = m / scale                            # scaled: eigenvalues and trace cannot overflow
    unit = 0.5 * (unit + unit.T)
    diagonal = not unit[np.triu_indices(3, 1)].any()
    moments = np.diag(unit) if diagonal else np.linalg.eigvalsh(unit)   # principal moments
    if moments.min() < -1e-12:
        raise SpecError(field, value, valid)
    # the second moments tr(I)/2 − λ_i >= 0, i.e. λ_max <= the sum of the other two
    if float(moments.sum() - 2.0 * moments.max()) < -INERTIA_RTOL:
        raise SpecError(field, value, valid + ", each principal moment at most the sum of the "
                        f"other two (Ixx + Iyy >= Izz, ...; relative tolerance {INERTIA_RTOL})")
    finite_product(field, value, float(m[0, 0]) + float(m[1, 1]) + float(m[2, 2]),
                   "the trace Ixx + Iyy + Izz (kg·m²)")
    out = (m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2])
    return tuple(float(x) for x in out)  # type: ignore[return-value]


def real_numbers(name: str, value: Any, unit: str,
                 sizes: tuple[int | None, ...] = (None, None)) -> np.ndarray:
    """``value`` (a number, or numbers nested as deep as ``sizes`` has entries, each level at
    most that long; None: any length) as a float64 array, or :class:`InputShapeError` naming
    ``name``.

    Refuses what NumPy would convert silently but is not a number: ``True`` (1 to NumPy),
    ``"1"``, ``b"1"``, ``1j``, ``None``, an int beyond float64. A float64 array is taken as it
    is. Entries may be NaN or infinite: see :func:`finite_array`.
    """
    if not (isinstance(value, np.ndarray) and value.dtype == np.float64):
        where = _first_non_number(value, sizes, "")
        if where is not None:
            index, bad = where
            raise InputShapeError(f"{name}{index} = {reprlib.repr(bad)} is not a real number; "
                                  f"expected real numbers ({unit})")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputShapeError(f"{name} must be real numbers ({unit}): {exc}") from None


def numbers_array(name: str, value: Any, shape: tuple[int, ...], unit: str) -> np.ndarray:
    """:func:`real_numbers` of ``shape``, or :class:`InputShapeError` naming ``name``."""
    a = real_numbers(name, value, unit, shape)
    if a.shape != shape:
        raise InputShapeError(f"{name} has shape {a.shape}, expected {shape} ({unit})")
    return a


def finite_array(name: str, value: Any, shape: tuple[int, ...], unit: str) -> np.ndarray:
    """:func:`numbers_array` whose entries are also finite (no NaN, no infinity)."""
    a = numbers_array(name, value, shape, unit)
    if not np.isfinite(a).all():
        i = int(np.flatnonzero(~np.isfinite(a.ravel()))[0])
        raise InputShapeError(f"{name}[{i}] = {a.ravel()[i]} is non-finite; expected finite "
                              f"values ({unit})")
    return a


def _first_non_number(value: Any, sizes: tuple[int | None, ...],
                      index: str) -> tuple[str, Any] | None:
    """The index (``"[1][0]"``) and value of the first entry of ``value`` that is not a real
    number, or None. Only ``len(sizes)`` levels are read, and a level longer than its size is
    not read at all: deeper or longer nestings are left to the shape check, so a hostile input
    costs nothing."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":
            return None
        if value.ndim == 0:
            value = value.item()
    if isinstance(value, (list, tuple, np.ndarray)):
        if sizes and (sizes[0] is None or len(value) <= sizes[0]):
            for i, x in enumerate(value):
                where = _first_non_number(x, sizes[1:], f"{index}[{i}]")
                if where is not None:
                    return where
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return index, value
    return None


def _real(field: str, value: Any, valid: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise SpecError(field, value, valid)
    try:
        return float(value)
    except (OverflowError, ValueError, TypeError):      # 10**400, a broken __float__
        raise SpecError(field, value, valid) from None


def vector(name: str, value: Any, size: int, unit: str) -> np.ndarray:
    """:func:`finite_array` of shape ``(size,)``: a vector of ``size`` finite real numbers."""
    return finite_array(name, value, (size,), unit)


def gravity_vector(value: Any, field: str = "gravity") -> tuple[float, float, float]:
    """``value`` as a gravity acceleration (gx, gy, gz), m/s², in the base frame: three finite
    real numbers (all zero for none), or :class:`SpecError` naming ``field``, the value and
    this range."""
    try:
        g = vector(field, value, 3, "m/s²")
    except InputShapeError as exc:
        raise SpecError(field, value, "a finite 3-vector (gx, gy, gz) in the base frame, m/s², "
                        f"e.g. (0, 0, -9.80665) ({exc})") from None
    return (float(g[0]), float(g[1]), float(g[2]))


def file_path(field: str, value: Any) -> Path:
    """``value`` as a :class:`~pathlib.Path`, or :class:`SpecError` naming ``field`` unless it is
    a non-empty ``str`` or ``os.PathLike`` of ``str`` without a NUL character."""
    valid = "a file path (a non-empty str or os.PathLike, without NUL characters)"
    try:
        text = os.fspath(value)
    except TypeError:
        raise SpecError(field, value, valid) from None
    if not isinstance(text, str) or not text or "\0" in text:
        raise SpecError(field, value, valid)
    return Path(text)


def xml_name(field: str, value: Any) -> str:
    """``value`` if it is a non-empty ``str`` that XML can hold (no control characters), else
    :class:`SpecError` naming ``field``."""
    if (not isinstance(value, str) or not value.strip()
            or any(ord(c) < 32 or 0xD800 <= ord(c) <= 0xDFFF or ord(c) in (0xFFFE, 0xFFFF)
                   for c in value)):
        raise SpecError(field, value, "a non-empty name without control characters")
    return value

"""Short ``repr`` for result dataclasses: shapes and a few numbers, never whole arrays
(internal)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

#: Arrays up to this many entries are shown in full; larger ones by shape and range.
SHOWN_ENTRIES = 6
#: Longest text of one field in a summary.
FIELD_CHARS = 80


def summary_repr(obj: Any) -> str:
    """``ClassName(field=value, ...)`` with large arrays summarised by shape and range.

    The result is one line whatever the size of the model (a LinearModel at N = 50 holds
    several 100×100 matrices); use the attributes themselves for the numbers.
    """
    parts = [f"{f.name}={_short(getattr(obj, f.name))}"
             for f in dataclasses.fields(obj) if f.repr]
    return f"{type(obj).__name__}({', '.join(parts)})"


def _short(value: Any) -> str:
    if isinstance(value, np.ndarray):
        if value.size <= SHOWN_ENTRIES:
            return np.array2string(value, precision=6, separator=", ").replace("\n", "")
        text = f"<array {'x'.join(map(str, value.shape))} {value.dtype}"
        if value.dtype.kind in "fiu" and value.size:
            finite = value[np.isfinite(value)] if value.dtype.kind == "f" else value
            if finite.size:
                text += f", {finite.min():.4g} .. {finite.max():.4g}"
        return text + ">"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (tuple, list)) and len(value) > SHOWN_ENTRIES:
        head = ", ".join(_short(v) for v in value[:3])
        return f"({head}, ... {len(value)} items)"
    if isinstance(value, dict) and len(value) > SHOWN_ENTRIES:
        return f"<dict of {len(value)} items>"
    text = repr(value)
    return text if len(text) <= FIELD_CHARS else text[:FIELD_CHARS - 3] + "..."

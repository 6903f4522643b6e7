"""How much memory Pinocchio's ``Data`` needs, and a check made before building one.

``pinocchio.Data`` holds four nv×nv×nv tensors of doubles (the kinematic Hessian and the
derivatives of the joint-space inertia; upstream issue stack-of-tasks/pinocchio#2949), allocated
whatever algorithms are used. Measured here with pin 4.1: the resident size grows by 32·nv³ bytes
and peaks at 64·nv³ bytes while the tensors are built (a temporary copy), about 4.1 GB at
nv = 400. flexchain refuses, before it allocates anything, a model whose peak does not fit.
"""

from __future__ import annotations

import os

from typing import Any

from .errors import ModelTooLargeError

__all__ = ["data_bytes", "available_memory", "check_fits", "max_dofs", "model_dofs",
           "max_segments", "check_spec_fits"]

#: Peak bytes per nv³ while ``pinocchio.Data`` is constructed (measured, see module docstring).
PEAK_BYTES_PER_NV3 = 64
#: Bytes per nv² and per nv for the other members (upper bounds). Measured with pin 4.1 as the
#: peak VmHWM growth minus 64·nv³: 855, 692, 622, 588 bytes per nv² at nv = 50, 100, 200, 300.
_BYTES_PER_NV2 = 96 * 8
_BYTES_PER_NV = 4096


def data_bytes(nv: int) -> int:
    """Estimated peak memory to build ``pinocchio.Data`` for ``nv`` velocity DoFs, bytes."""
    return PEAK_BYTES_PER_NV3 * nv**3 + _BYTES_PER_NV2 * nv**2 + _BYTES_PER_NV * nv + 2**20


def available_memory() -> int:
    """Memory available to this process now, bytes (``MemAvailable``, else total physical)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - exotic platforms
        return 2**63 - 1


def max_dofs(budget_bytes: int) -> int:
    """The largest nv whose :func:`data_bytes` fits in ``budget_bytes``."""
    lo, hi = 0, 1
    while data_bytes(hi) <= budget_bytes:
        hi *= 2
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if data_bytes(mid) <= budget_bytes else (lo, mid)
    return lo


def check_fits(nv: int, max_memory: int | None = None) -> int:
    """Raise :class:`~flexchain.errors.ModelTooLargeError` unless ``Data`` for ``nv`` fits.

    Parameters
    ----------
    nv : int
        Velocity DoFs of the model.
    max_memory : int, optional
        Budget in bytes; default: 90 % of the memory available now.

    Returns
    -------
    int
        The estimate, bytes.
    """
    need = data_bytes(nv)
    budget = int(0.9 * available_memory()) if max_memory is None else int(max_memory)
    if need > budget:
        raise ModelTooLargeError(nv, need, budget)
    return need


def _per_node(link: Any) -> int:
    return (1 if link.bending == "planar" else 3) + (1 if link.axial else 0)


def model_dofs(item: Any, segments: int | None = None) -> int:
    """Joint coordinates nv of the model of a FlexibleLink or an Arm, without building it.

    ``segments`` (optional) replaces every flexible link's segment count, to ask "what if".
    A spatial node has 3 coordinates (4 with axial stretch), a planar one 1 (2).
    """
    from .arm import Arm

    if isinstance(item, Arm):
        links = item.flexible_links
        driven = len(item.joints)
    else:
        links = (item,)
        driven = 0 if item.hub is None else 1
    return driven + sum((lk.segments if segments is None else segments) * _per_node(lk)
                        for lk in links)


def max_segments(item: Any, max_memory: int | None = None) -> int:
    """The largest segment count per flexible link whose model fits in memory (0 if none).

    Parameters
    ----------
    item : FlexibleLink or Arm
        The spec; every flexible link gets the same count.
    max_memory : int, optional
        Budget in bytes (default: 90 % of the memory available now).
    """
    budget = int(0.9 * available_memory()) if max_memory is None else int(max_memory)
    nv_max = max_dofs(budget)
    per_segment = model_dofs(item, 1) - model_dofs(item, 0)
    return max(0, (nv_max - model_dofs(item, 0)) // per_segment)


def check_spec_fits(item: Any, max_memory: int | None = None) -> int:
    """:func:`check_fits` for a FlexibleLink or an Arm, before any URDF is rendered; the error
    names the largest segment count per link that would fit. Returns the estimate, bytes."""
    nv = model_dofs(item)
    try:
        return check_fits(nv, max_memory)
    except ModelTooLargeError as exc:
        n = max_segments(item, max_memory)
        raise ModelTooLargeError(nv, exc.required_bytes, exc.available_bytes,
                                 f"at most {n} segments per flexible link fit") from None

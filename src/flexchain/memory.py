"""How much memory Pinocchio's ``Data`` needs, and a check made before building one.

``pinocchio.Data`` holds four nv×nv×nv tensors of doubles (the kinematic Hessian and the
derivatives of the joint-space inertia; upstream issue stack-of-tasks/pinocchio#2949), allocated
whatever algorithms are used. Measured here with pin 4.1: the resident size grows by 32·nv³ bytes
and peaks at 64·nv³ bytes while the tensors are built (a temporary copy), about 4.1 GB at
nv = 400. flexchain refuses, before it allocates anything, a model whose peak does not fit.
"""

from __future__ import annotations

import os

from .errors import ModelTooLargeError

__all__ = ["data_bytes", "available_memory", "check_fits", "max_dofs"]

#: Peak bytes per nv³ while ``pinocchio.Data`` is constructed (measured, see module docstring).
PEAK_BYTES_PER_NV3 = 64
#: Bytes per nv² and per nv for the other members (generous upper bounds).
_BYTES_PER_NV2 = 64 * 8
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

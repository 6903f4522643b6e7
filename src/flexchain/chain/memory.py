"""How much memory Pinocchio's ``Data`` needs, and a check made before building one.

``pinocchio.Data`` holds four nv×nv×nv tensors of doubles (the kinematic Hessian and the
derivatives of the joint-space inertia; upstream issue stack-of-tasks/pinocchio#2949), allocated
whatever algorithms are used. Measured here with pin 4.1: the resident size grows by 32·nv³ bytes
and peaks at 64·nv³ bytes while the tensors are built (a temporary copy), about 4.1 GB at
nv = 400. flexchain refuses, before it allocates anything, a model whose peak does not fit.
"""

from __future__ import annotations

import math
import os
from typing import Any

from flexchain.errors import ModelTooLargeError, SpecError

__all__ = ["data_bytes", "available_memory", "memory_limits", "memory_budget", "check_fits",
           "max_dofs", "model_dofs", "max_segments", "check_spec_fits", "simulation_bytes",
           "check_simulation_fits"]

#: Peak bytes per nv³ while ``pinocchio.Data`` is constructed (measured, see module docstring).
PEAK_BYTES_PER_NV3 = 64
#: Bytes per nv² and per nv for the other members (upper bounds). Measured with pin 4.1 as the
#: peak VmHWM growth minus 64·nv³: 855, 692, 622, 588 bytes per nv² at nv = 50, 100, 200, 300.
_BYTES_PER_NV2 = 96 * 8
_BYTES_PER_NV = 4096


def data_bytes(nv: int) -> int:
    """Estimated peak memory to build ``pinocchio.Data`` for ``nv`` velocity DoFs, bytes."""
    return PEAK_BYTES_PER_NV3 * nv**3 + _BYTES_PER_NV2 * nv**2 + _BYTES_PER_NV * nv + 2**20


def memory_limits() -> dict[str, int]:
    """What this process may still allocate, bytes, by each limit that applies to it.

    Keys: ``"MemAvailable"`` (the machine's free memory, /proc/meminfo, else physical memory),
    ``"cgroup memory.max"`` (cgroup v2: memory.max − memory.current; v1: memory.limit_in_bytes −
    memory.usage_in_bytes), ``"RLIMIT_AS"`` (the soft address-space limit, ``ulimit -v``, minus
    the address space the process already maps). A limit that is not set is left out.
    """
    out: dict[str, int] = {"MemAvailable": _mem_available()}
    cgroup = _cgroup_headroom()
    if cgroup is not None:
        out["cgroup memory.max"] = cgroup
    rlimit = _rlimit_headroom()
    if rlimit is not None:
        out["RLIMIT_AS"] = rlimit
    return out


def available_memory() -> int:
    """Memory this process can still allocate now, bytes: the tightest of :func:`memory_limits`."""
    return min(memory_limits().values())


def _tightest() -> tuple[str, int]:
    name, value = min(memory_limits().items(), key=lambda kv: kv[1])
    return name, value


def _mem_available() -> int:
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - exotic platforms
        return 2**63 - 1


def _read_int(path: str) -> int | None:
    try:
        with open(path, encoding="ascii") as fh:
            text = fh.read().strip()
    except OSError:
        return None
    if text == "max":
        return None
    try:
        value = int(text)
    except ValueError:
        return None
    return None if value >= 2**60 else value        # v1 writes ~2^63 for "no limit"


def _cgroup_headroom() -> int | None:
    """Limit minus usage of this process's memory cgroup (v2 or v1), bytes; None if unlimited."""
    try:
        with open("/proc/self/cgroup", encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except OSError:
        return None
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, path = parts
        if controllers == "":                                           # cgroup v2
            base = "/sys/fs/cgroup"
            candidates = [(f"{base}{path}/memory.max", f"{base}{path}/memory.current"),
                          (f"{base}/memory.max", f"{base}/memory.current")]
        elif "memory" in controllers.split(","):                        # cgroup v1
            base = "/sys/fs/cgroup/memory"
            candidates = [(f"{base}{path}/memory.limit_in_bytes",
                           f"{base}{path}/memory.usage_in_bytes"),
                          (f"{base}/memory.limit_in_bytes", f"{base}/memory.usage_in_bytes")]
        else:
            continue
        for limit_file, usage_file in candidates:
            if os.path.exists(limit_file):
                limit = _read_int(limit_file)
                if limit is None:
                    break
                usage = _read_int(usage_file) or 0
                return max(0, limit - usage)
    return None


def _rlimit_headroom() -> int | None:
    """Soft RLIMIT_AS minus the address space already mapped (VmSize), bytes; None if unlimited."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    used = 0
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    used = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError):  # pragma: no cover
        pass
    return max(0, int(soft) - used)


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
        Budget in bytes, a finite number > 0; default: 90 % of the tightest of the limits
        :func:`memory_limits` reports (free memory, the cgroup's memory.max, RLIMIT_AS).

    Returns
    -------
    int
        The estimate, bytes.
    """
    need = data_bytes(nv)
    budget, limit = memory_budget(max_memory)
    if need > budget:
        raise ModelTooLargeError(nv, need, budget, max_dofs(budget), limit)
    return need


def memory_budget(max_memory: float | None = None) -> tuple[int, str]:
    """The budget :func:`check_fits` uses, bytes, and where it comes from (for messages)."""
    if max_memory is None:
        source, free = _tightest()
        return int(0.9 * free), f"90 % of {source}"
    return int(_budget(max_memory)), "max_memory"


def _budget(max_memory: object) -> float:
    """``max_memory`` checked: a finite number of bytes > 0."""
    import numbers

    if (isinstance(max_memory, bool) or not isinstance(max_memory, numbers.Real)
            or not math.isfinite(float(max_memory)) or float(max_memory) <= 0):
        raise SpecError("max_memory", max_memory, "None or a finite number of bytes > 0")
    return float(max_memory)


def simulation_bytes(nv: int, duration: float, dt: float, integrator: str,
                     record_every: int | None = None, max_samples: int = 20_000) -> int:
    """Estimated memory a simulation allocates for its samples, bytes.

    Every kept sample holds t, q, v and the tip position (2·nv + 4 doubles), twice (the
    recorder's buffers and the returned arrays). ``"radau"``/``"bdf"`` also build the array of
    all output times at ``dt`` before thinning it (two arrays of ``duration/dt`` doubles).
    """
    steps = max(1, math.ceil(duration / dt - 1e-9))
    every = record_every if record_every is not None else max(1, math.ceil(steps / max_samples))
    kept = steps // every + 2
    total = 2 * 8 * (2 * nv + 4) * kept
    if integrator in ("radau", "bdf"):
        total += 2 * 8 * (steps + 2)
    return int(total)


def check_simulation_fits(nv: int, duration: float, dt: float, integrator: str,
                          record_every: int | None = None, max_samples: int = 20_000) -> int:
    """Raise :class:`~flexchain.errors.SpecError` naming ``dt`` if the samples would not fit.

    The budget is half of what the process may still allocate (:func:`available_memory`): the
    other half is left for the integrator's own work. Returns the estimate, bytes.
    """
    need = simulation_bytes(nv, duration, dt, integrator, record_every, max_samples)
    budget = available_memory() // 2
    if need > budget:
        steps = math.ceil(duration / dt - 1e-9)
        field, value = ("record_every", record_every) if (
            record_every is not None and integrator not in ("radau", "bdf")) else ("dt", dt)
        raise SpecError(field, value,
                        f"a value for which the {steps:.3g} steps over duration = {duration:g} s "
                        f"fit in memory: the samples would need about {need / 2**30:.3g} GiB, "
                        f"{budget / 2**30:.3g} GiB is available (half of what is free)")
    return need


def _per_node(link: Any) -> int:
    return (1 if link.bending == "planar" else 3) + (1 if link.axial else 0)


def model_dofs(item: Any, segments: int | None = None) -> int:
    """Joint coordinates nv of the model of a FlexibleLink or an Arm, without building it.

    ``segments`` (optional) replaces every flexible link's segment count, to ask "what if".
    A spatial node has 3 coordinates (4 with axial stretch), a planar one 1 (2).
    """
    from flexchain.description.arm import Arm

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
    budget, _ = memory_budget(max_memory)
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
        raise ModelTooLargeError(nv, exc.required_bytes, exc.available_bytes, exc.max_nv, exc.limit,
                                 hint=f"at most {n} segments per flexible link fit") from None

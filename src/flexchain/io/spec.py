"""Flexible links from TOML spec files (SI units), as used by ``flexchain generate arm.toml``.

Format (every value in SI units; ``[hub]`` is optional)::

    [beam]
    section = "rectangular"        # or "circular" (diameter), "tube" (outer/inner_diameter)
    length = 0.5                   # m
    width = 0.08                   # m
    thickness = 0.001              # m
    youngs_modulus = 200e9         # Pa
    density = 7850.0               # kg/m³
    poisson_ratio = 0.3            # or shear_modulus (Pa)

    [link]
    segments = 50
    layout = "hencky"              # or "uniform"
    plane = "vertical"             # or "lateral"
    tip_mass = 0.2                 # kg
    damping_ratio = 0.02           # or joint_damping (N·m·s/rad)

    [hub]
    inertia = 5e-3                 # kg·m²
    axis = "z"

``[link]`` also takes ``bending = "spatial"`` and ``axial = true``. A stepped beam is a list of
``[[beam.piece]]`` tables (each a uniform ``[beam]``, root first); a linear taper is a ``[beam]``
of the root section with a ``[beam.tip]`` table of the tip's dimensions (``width``,
``thickness``; ``diameter``; ``outer_diameter``, ``inner_diameter``). An arm is a list of parts,
base outwards, instead of the three tables (every value SI)::

    [arm]
    name = "two_link"
    payload_mass = 0.2             # kg

    [[part]]
    type = "joint"                 # a DrivenJoint: name, axis, lower, upper, effort, velocity,
    name = "shoulder"              #   rotor_inertia (kg·m²), gear_ratio, damping (N·m·s/rad)
    axis = "y"

    [[part]]
    type = "rigid"                 # a RigidLink: name, length (m), mass (kg), radius, com, inertia
    name = "upper"
    length = 0.3
    mass = 1.2

    [[part]]
    type = "flexible"              # a FlexibleLink: a [part.beam] and a [part.link] table as above
    [part.beam]
    section = "rectangular"
    ...
    [part.link]
    segments = 30
    name_prefix = "fore_"

Either kind of spec may add PD actuators on its driven joints (a link's ``hub``, an arm's
``type = "joint"`` parts), constants only, which :func:`flexchain.build` puts on the model::

    [[actuators]]
    joint = "hub"
    kp = 20.0                      # N·m/rad
    kd = 1.0                       # N·m·s/rad
    target = 0.5                   # rad; also velocity (rad/s), feedforward (N·m)
    torque_limit = 5.0             # N·m (default: none)

Either kind may set the gravity that :func:`flexchain.build` gives the model, a top-level key
before the first table: a finite 3-vector (gx, gy, gz) in the base frame, m/s² (default
(0, 0, -9.80665); a URDF has no gravity, so the generated URDF does not carry it)::

    gravity = [0.0, 0.0, 9.80665]  # a base on a ceiling: the beam sags towards +z
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from flexchain.description.actuator import PD
from flexchain.description.arm import Arm, DrivenJoint, RigidLink
from flexchain.description.beam import Beam
from flexchain.description.link import FlexibleLink, Hub
from flexchain.description.nonuniform import SteppedBeam, TaperedBeam
from flexchain.errors import FileFormatError, SpecError
from flexchain.limits import Limits, resolve
from flexchain.validation import gravity_vector

__all__ = ["load_spec", "link_from_dict", "arm_from_dict"]

_BEAM_KEYS = {
    "rectangular": ("length", "width", "thickness"),
    "circular": ("length", "diameter"),
    "tube": ("length", "outer_diameter", "inner_diameter"),
}
_MATERIAL = ("youngs_modulus", "density")
_MATERIAL_OPTIONAL = ("shear_modulus", "poisson_ratio")
_LINK_KEYS = ("segments", "layout", "plane", "tip_mass", "tip_inertia", "damping_ratio",
              "joint_damping", "name_prefix", "bending", "axial")
_JOINT_KEYS = ("name", "axis", "lower", "upper", "effort", "velocity", "rotor_inertia",
               "gear_ratio", "damping")
_RIGID_KEYS = ("name", "length", "mass", "radius", "com", "inertia")
_ARM_KEYS = ("name", "payload_mass", "payload_inertia")
_HUB_KEYS = ("inertia", "axis", "damping")
_ACTUATOR_KEYS = ("joint", "kp", "kd", "target", "velocity", "feedforward", "torque_limit")


def load_spec(path: str | os.PathLike[str], *,
              limits: Limits | None = None) -> FlexibleLink | Arm:
    """Read a TOML spec file into a :class:`FlexibleLink` or an
    :class:`~flexchain.description.arm.Arm` (see the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.
    limits : Limits, optional
        Work limits; a file larger than ``limits.max_input_bytes`` bytes is refused before it
        is read.

    Raises
    ------
    FileFormatError
        The file is missing, a folder, unreadable, too large, not UTF-8 or not TOML (nested
        too deep included); the message names the file.
    SpecError
        A table, key or value the spec may not hold; the message names the file, the key, the
        value and what is valid.
    """
    lim = resolve(limits)
    if not isinstance(path, (str, os.PathLike)):
        raise SpecError("path", path, "the path of a TOML spec file (str or os.PathLike)")
    p = Path(path)
    name = str(p)
    if p.is_dir():
        raise FileFormatError(f"spec file {name!r} is a directory, not a TOML file")
    cap = lim.max_input_bytes
    too_large = (f"spec file {name!r} is larger than limits.max_input_bytes = {cap} bytes; "
                 "pass limits=Limits(max_input_bytes=...) to read it")
    try:
        with p.open("rb") as f:
            size = os.fstat(f.fileno()).st_size
            raw = f.read(cap + 1) if size <= cap else b""   # a pipe or a device: size 0
    except FileNotFoundError:
        raise FileFormatError(f"spec file not found: {name!r}") from None
    except FileFormatError:
        raise
    except (OSError, ValueError) as exc:          # ValueError: a NUL byte in the path
        raise FileFormatError(f"spec file {name!r} cannot be read: "
                              f"{getattr(exc, 'strerror', None) or exc}") from None
    if size > cap or len(raw) > cap:
        raise FileFormatError(too_large)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{name!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise FileFormatError(f"{name!r} is not valid TOML for flexchain: its arrays or tables "
                              "are nested deeper than Python can parse") from None
    try:
        actuators = _actuators(data.pop("actuators", []))
        gravity = data.pop("gravity", None)
        if gravity is not None:
            gravity = gravity_vector(gravity, "gravity (top level)")
        link: FlexibleLink | Arm = (arm_from_dict(data) if "arm" in data or "part" in data
                                    else link_from_dict(data))
        extra: dict[str, Any] = {"actuators": actuators} if actuators else {}
        extra.update({"gravity": gravity} if gravity is not None else {})
        return dataclasses.replace(link, **extra) if extra else link
    except SpecError as exc:
        raise _prefixed(exc, name) from None


def _actuators(tables: Any) -> tuple[PD, ...]:
    """The ``[[actuators]]`` tables as PDs (constant targets: a TOML value is a number)."""
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise SpecError("[[actuators]]", tables, "TOML tables, each with a joint and gains")
    out = []
    for k, table in enumerate(tables):
        where = f"[[actuators]] {k}"
        _unknown(table, where, _ACTUATOR_KEYS)
        if "joint" not in table:
            raise SpecError(f"{where}.joint", None, "present: the driven joint's name")
        for key, value in table.items():
            if key != "joint" and not isinstance(value, (int, float)):
                raise SpecError(f"{where}.{key}", value, "a number (SI units)")
        with _within(where):
            out.append(PD(**table))
    return tuple(out)


def _prefixed(exc: SpecError, where: str) -> SpecError:
    """The same refusal (field, value, valid), its message prefixed with ``where`` (a file,
    a table)."""
    err = SpecError(exc.field, exc.value, exc.valid)
    err.args = (f"{where}: {exc}",)
    return err


@contextmanager
def _within(where: str) -> Iterator[None]:
    """Prefix the message of a constructor's refusal with the table it came from."""
    try:
        yield
    except SpecError as exc:
        raise _prefixed(exc, where) from None


def arm_from_dict(data: dict[str, Any]) -> Arm:
    """Build an :class:`~flexchain.description.arm.Arm` from the parsed tables ``arm`` and
    ``part``."""
    if not isinstance(data, dict):
        raise SpecError("spec", data, "a dict of TOML tables ([arm] and [[part]])")
    extra = sorted(set(data) - {"arm", "part"})
    if extra:
        raise SpecError(f"[{extra[0]}]", data[extra[0]], "only [arm] and [[part]] in an arm spec")
    arm_t = _table(data, "arm", required=False)
    _unknown(arm_t, "arm", _ARM_KEYS)
    parts_t = data.get("part")
    if not isinstance(parts_t, list) or not parts_t:
        raise SpecError("[[part]]", parts_t, "one or more [[part]] tables")
    parts: list[Any] = []
    for k, part in enumerate(parts_t):
        if not isinstance(part, dict):
            raise SpecError(f"[[part]] {k}", part, "a TOML table")
        part = dict(part)
        kind = part.pop("type", None)
        where = f"[[part]] {k}"
        if kind == "joint":
            _unknown(part, where, _JOINT_KEYS)
            with _within(where):
                parts.append(DrivenJoint(**part))
        elif kind == "rigid":
            _unknown(part, where, _RIGID_KEYS)
            with _within(where):
                parts.append(RigidLink(**part))
        elif kind == "flexible":
            with _within(where):
                parts.append(link_from_dict(part))
        else:
            raise SpecError(f"{where}.type", kind, "'joint', 'rigid' or 'flexible'")
    with _within("[arm]"):
        return Arm(tuple(parts), **arm_t)


def _table(data: dict[str, Any], name: str, required: bool = True) -> dict[str, Any]:
    value = data.get(name)
    if value is None:
        if required:
            raise SpecError(f"[{name}]", None, f"a [{name}] table in the spec")
        return {}
    if not isinstance(value, dict):
        raise SpecError(f"[{name}]", value, f"a TOML table [{name}]")
    return value


def _unknown(table: dict[str, Any], name: str, allowed: tuple[str, ...]) -> None:
    """Refuse a key of ``table`` not in ``allowed``; ``name`` is the table's TOML name (``beam``)
    or, for an element of an array of tables, its label (``[[part]] 1``)."""
    extra = sorted(set(table) - set(allowed))
    if extra:
        where = name if name.startswith("[") else f"[{name}]"
        raise SpecError(f"{where}.{extra[0]}", table[extra[0]],
                        "one of the keys " + ", ".join(allowed))


def _uniform_beam(beam_t: dict[str, Any], where: str) -> Beam:
    section = beam_t.pop("section", "rectangular")
    if not isinstance(section, str) or section not in _BEAM_KEYS:
        raise SpecError(f"[{where}].section", section, "'rectangular', 'circular' or 'tube'")
    geometry = _BEAM_KEYS[section]
    _unknown(beam_t, where, geometry + _MATERIAL + _MATERIAL_OPTIONAL)
    for key in geometry + _MATERIAL:
        if key not in beam_t:
            raise SpecError(f"[{where}].{key}", None, "present (SI units)")
    makers: dict[str, Callable[..., Beam]] = {
        "rectangular": Beam.rectangular, "circular": Beam.circular, "tube": Beam.tube}
    make = makers[section]
    with _within(f"[{where}]"):
        return make(*(beam_t[k] for k in geometry), beam_t["youngs_modulus"], beam_t["density"],
                    shear_modulus=beam_t.get("shear_modulus"),
                    poisson_ratio=beam_t.get("poisson_ratio"))


def _beam(beam_t: dict[str, Any], where: str) -> Any:
    """A uniform beam; a SteppedBeam from ``[[beam.piece]]`` tables (each a uniform beam); or a
    TaperedBeam from a root beam table plus a ``[beam.tip]`` table of tip section dimensions."""
    if "piece" in beam_t:
        pieces = beam_t.pop("piece")
        if beam_t:
            raise SpecError(f"[{where}].{sorted(beam_t)[0]}", beam_t[sorted(beam_t)[0]],
                            f"inside a [[{where}.piece]] table")
        if not isinstance(pieces, list) or not all(isinstance(t, dict) for t in pieces):
            raise SpecError(f"[[{where}.piece]]", pieces, "one or more TOML tables")
        made = tuple(_uniform_beam(dict(t), f"{where}.piece {k}") for k, t in enumerate(pieces))
        with _within(f"[[{where}.piece]]"):
            return SteppedBeam(made)
    if "tip" in beam_t:
        tip_t = beam_t.pop("tip")
        root = _uniform_beam(dict(beam_t), where)
        if not isinstance(tip_t, dict):
            raise SpecError(f"[{where}.tip]", tip_t, "a TOML table of tip section dimensions")
        dims = _BEAM_KEYS[root.section.kind][1:]
        _unknown(tip_t, f"{where}.tip", dims)
        for key in dims:
            if key not in tip_t:
                raise SpecError(f"[{where}.tip].{key}", None, "present (SI units)")
        with _within(f"[{where}.tip]"):
            tip = type(root.section)(*(tip_t[k] for k in dims))
            return TaperedBeam(root.length, root.section, tip, root.youngs_modulus,
                               root.density, root.shear_modulus)
    return _uniform_beam(beam_t, where)


def link_from_dict(data: dict[str, Any]) -> FlexibleLink:
    """Build a :class:`FlexibleLink` from the parsed spec tables ``beam``, ``link``, ``hub``."""
    if not isinstance(data, dict):
        raise SpecError("spec", data, "a dict of TOML tables ([beam], [link], [hub])")
    extra = sorted(set(data) - {"beam", "link", "hub"})
    if extra:
        raise SpecError(f"[{extra[0]}]", data[extra[0]], "only the tables [beam], [link], [hub]")
    beam = _beam(dict(_table(data, "beam")), "beam")
    link_t = _table(data, "link", required=False)
    _unknown(link_t, "link", _LINK_KEYS)
    hub_t = _table(data, "hub", required=False)
    _unknown(hub_t, "hub", _HUB_KEYS)
    if hub_t and "inertia" not in hub_t:
        raise SpecError("[hub].inertia", None, "present in a [hub] table, kg·m²")
    with _within("[hub]"):
        hub = Hub(**hub_t) if hub_t else None
    with _within("[link]"):
        return FlexibleLink(beam, hub=hub, **link_t)  # the constructors take lists for vectors

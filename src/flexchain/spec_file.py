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
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

from .beam import Beam
from .errors import FileFormatError, SpecError
from .link import FlexibleLink, Hub

__all__ = ["load_spec", "link_from_dict"]

_BEAM_KEYS = {
    "rectangular": ("length", "width", "thickness"),
    "circular": ("length", "diameter"),
    "tube": ("length", "outer_diameter", "inner_diameter"),
}
_MATERIAL = ("youngs_modulus", "density")
_MATERIAL_OPTIONAL = ("shear_modulus", "poisson_ratio")
_LINK_KEYS = ("segments", "layout", "plane", "tip_mass", "tip_inertia", "damping_ratio",
              "joint_damping", "name_prefix")
_HUB_KEYS = ("inertia", "axis", "damping")


def load_spec(path: str | os.PathLike[str]) -> FlexibleLink:
    """Read a TOML spec file into a :class:`FlexibleLink` (see the module docstring)."""
    p = Path(path)
    if p.is_dir():
        raise FileFormatError(f"spec file {str(p)!r} is a directory, not a TOML file")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileFormatError(f"spec file not found: {str(p)!r}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{str(p)!r} is not valid TOML: {exc}") from None
    return link_from_dict(data)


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
    extra = sorted(set(table) - set(allowed))
    if extra:
        raise SpecError(f"[{name}].{extra[0]}", table[extra[0]],
                        "one of the keys " + ", ".join(allowed))


def link_from_dict(data: dict[str, Any]) -> FlexibleLink:
    """Build a :class:`FlexibleLink` from the parsed spec tables ``beam``, ``link``, ``hub``."""
    extra = sorted(set(data) - {"beam", "link", "hub"})
    if extra:
        raise SpecError(f"[{extra[0]}]", data[extra[0]], "only the tables [beam], [link], [hub]")
    beam_t = dict(_table(data, "beam"))
    section = beam_t.pop("section", "rectangular")
    if section not in _BEAM_KEYS:
        raise SpecError("[beam].section", section, "'rectangular', 'circular' or 'tube'")
    geometry = _BEAM_KEYS[section]
    _unknown(beam_t, "beam", geometry + _MATERIAL + _MATERIAL_OPTIONAL)
    for key in geometry + _MATERIAL:
        if key not in beam_t:
            raise SpecError(f"[beam].{key}", None, "present (SI units)")
    make = {"rectangular": Beam.rectangular, "circular": Beam.circular, "tube": Beam.tube}[section]
    beam = make(*(beam_t[k] for k in geometry), beam_t["youngs_modulus"], beam_t["density"],
                shear_modulus=beam_t.get("shear_modulus"),
                poisson_ratio=beam_t.get("poisson_ratio"))
    link_t = _table(data, "link", required=False)
    _unknown(link_t, "link", _LINK_KEYS)
    hub_t = _table(data, "hub", required=False)
    _unknown(hub_t, "hub", _HUB_KEYS)
    if hub_t and "inertia" not in hub_t:
        raise SpecError("[hub].inertia", None, "present in a [hub] table, kg·m²")
    hub = Hub(**hub_t) if hub_t else None
    kwargs = dict(link_t)
    if isinstance(kwargs.get("joint_damping"), list):
        kwargs["joint_damping"] = tuple(kwargs["joint_damping"])
    return FlexibleLink(beam, hub=hub, **kwargs)

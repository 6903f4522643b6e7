"""Beam cross-sections: area, second moments, torsion constant and piece inertia (SI units).

The section lies in the local y-z plane of a beam whose axis is x. For the rectangle, ``width``
is along y and ``thickness`` along z, so vertical bending (in the x-z plane, about y) uses
``I_y = width·thickness³/12`` and lateral bending (x-y plane, about z)
``I_z = thickness·width³/12``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from flexchain.errors import SpecError
from flexchain.validation import TINY, positive

__all__ = ["Rectangular", "Circular", "Tube", "Section", "saint_venant_torsion_constant"]


def _check_derived(section: object, dims: dict[str, float]) -> None:
    """Refuse dimensions whose area, second moments or torsion constant overflow or underflow
    (to 0, or to a subnormal float64 that has lost its precision).

    The field named is the largest dimension on an overflow, the smallest on an underflow.
    """
    for name, unit in (("area", "m²"), ("I_y", "m⁴"), ("I_z", "m⁴"), ("J", "m⁴")):
        try:
            x = float(getattr(section, name))
        except (OverflowError, ZeroDivisionError, ValueError):
            x = math.inf
        if math.isfinite(x) and x >= TINY:
            continue
        pick = max if not 0.0 <= x < TINY else min
        field = pick(dims, key=lambda k: dims[k])
        given = ", ".join(f"{k} = {v!r} m" for k, v in dims.items())
        what = ("a finite number > 0" if not 0.0 < x < TINY
                else f"a finite number > 0 and a normal float64 (>= {TINY!r})")
        raise SpecError(field, dims[field],
                        f"dimensions whose {name} is {what} {unit} ({given} give {name} = {x!r})")


def saint_venant_torsion_constant(a: float, b: float, terms: int = 50) -> float:
    """Saint-Venant torsion constant of a solid rectangle, m⁴.

    Parameters
    ----------
    a, b : float
        Side lengths, m (either order).
    terms : int
        Terms of the series (odd n up to ``2·terms−1``); with 50 the truncated
        tail leaves J at most 2e-9 (relative) above the converged series (square, the worst case).

    Returns
    -------
    float
        ``J = a·b³/3 · (1 − 192/π⁵ · b/a · Σ_{n odd} tanh(nπa/2b)/n⁵)`` with ``a ≥ b``.
    """
    long, short = (a, b) if a >= b else (b, a)
    n = np.arange(1, 2 * terms, 2, dtype=float)
    # tanh saturates to 1 for large arguments, which keeps the series finite for thin strips.
    series = np.sum(np.tanh(n * math.pi * long / (2.0 * short)) / n**5)
    return long * short**3 / 3.0 * (1.0 - 192.0 / math.pi**5 * short / long * series)


@dataclass(frozen=True)
class Rectangular:
    """Solid rectangular section.

    Parameters
    ----------
    width : float
        Extent along the local y axis (in the plane of vertical bending's neutral axis), m.
    thickness : float
        Extent along the local z axis (vertical), m.
    """

    width: float
    thickness: float
    kind: Literal["rectangular"] = "rectangular"

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", positive("width", self.width))
        object.__setattr__(self, "thickness", positive("thickness", self.thickness))
        _check_derived(self, {"width": self.width, "thickness": self.thickness})

    @property
    def area(self) -> float:
        """Cross-section area, m²."""
        return self.width * self.thickness

    @property
    def I_y(self) -> float:
        """Second moment about the local y axis (vertical bending), m⁴."""
        return self.width * self.thickness**3 / 12.0

    @property
    def I_z(self) -> float:
        """Second moment about the local z axis (lateral bending), m⁴."""
        return self.thickness * self.width**3 / 12.0

    @property
    def J(self) -> float:
        """Saint-Venant torsion constant, m⁴."""
        return saint_venant_torsion_constant(self.width, self.thickness)

    @property
    def extent_y(self) -> float:
        """Outer size along y, m (used for visuals)."""
        return self.width

    @property
    def extent_z(self) -> float:
        """Outer size along z, m (used for visuals)."""
        return self.thickness

    def piece_inertia(self, mass: float, length: float) -> np.ndarray:
        """Principal inertia (Ixx, Iyy, Izz) of a solid box piece about its centre, kg·m²."""
        w, t = self.width, self.thickness
        return mass / 12.0 * np.array([w * w + t * t, length**2 + t * t, length**2 + w * w])

    def parameters(self) -> dict[str, float]:
        """The defining dimensions, m."""
        return {"width": self.width, "thickness": self.thickness}


@dataclass(frozen=True)
class Circular:
    """Solid circular section.

    Parameters
    ----------
    diameter : float
        Outer diameter, m.
    """

    diameter: float
    kind: Literal["circular"] = "circular"

    def __post_init__(self) -> None:
        object.__setattr__(self, "diameter", positive("diameter", self.diameter))
        _check_derived(self, {"diameter": self.diameter})

    @property
    def area(self) -> float:
        """Cross-section area, m²."""
        return math.pi * self.diameter**2 / 4.0

    @property
    def I_y(self) -> float:
        """Second moment about a diameter, m⁴."""
        return math.pi * self.diameter**4 / 64.0

    @property
    def I_z(self) -> float:
        """Second moment about a diameter, m⁴."""
        return self.I_y

    @property
    def J(self) -> float:
        """Torsion constant (polar moment), m⁴."""
        return math.pi * self.diameter**4 / 32.0

    @property
    def extent_y(self) -> float:
        """Outer size along y, m."""
        return self.diameter

    @property
    def extent_z(self) -> float:
        """Outer size along z, m."""
        return self.diameter

    def piece_inertia(self, mass: float, length: float) -> np.ndarray:
        """Principal inertia (Ixx, Iyy, Izz) of a solid cylinder piece about its centre, kg·m²."""
        r2 = (self.diameter / 2.0) ** 2
        transverse = mass * (3.0 * r2 + length**2) / 12.0
        return np.array([mass * r2 / 2.0, transverse, transverse])

    def parameters(self) -> dict[str, float]:
        """The defining dimensions, m."""
        return {"diameter": self.diameter}


@dataclass(frozen=True)
class Tube:
    """Hollow circular section.

    Parameters
    ----------
    outer_diameter, inner_diameter : float
        Diameters, m; ``0 < inner_diameter < outer_diameter``.
    """

    outer_diameter: float
    inner_diameter: float
    kind: Literal["tube"] = "tube"

    def __post_init__(self) -> None:
        do = positive("outer_diameter", self.outer_diameter)
        di = positive("inner_diameter", self.inner_diameter)
        if di >= do:
            raise SpecError(
                "inner_diameter", self.inner_diameter, f"a number in (0, outer_diameter = {do})"
            )
        object.__setattr__(self, "outer_diameter", do)
        object.__setattr__(self, "inner_diameter", di)
        _check_derived(self, {"outer_diameter": do, "inner_diameter": di})

    @property
    def area(self) -> float:
        """Cross-section area, m²."""
        return math.pi * (self.outer_diameter**2 - self.inner_diameter**2) / 4.0

    @property
    def I_y(self) -> float:
        """Second moment about a diameter, m⁴."""
        return math.pi * (self.outer_diameter**4 - self.inner_diameter**4) / 64.0

    @property
    def I_z(self) -> float:
        """Second moment about a diameter, m⁴."""
        return self.I_y

    @property
    def J(self) -> float:
        """Torsion constant (polar moment), m⁴."""
        return math.pi * (self.outer_diameter**4 - self.inner_diameter**4) / 32.0

    @property
    def extent_y(self) -> float:
        """Outer size along y, m."""
        return self.outer_diameter

    @property
    def extent_z(self) -> float:
        """Outer size along z, m."""
        return self.outer_diameter

    def piece_inertia(self, mass: float, length: float) -> np.ndarray:
        """Principal inertia (Ixx, Iyy, Izz) of a thick-walled tube piece about its centre,
        kg·m²."""
        r2 = (self.outer_diameter**2 + self.inner_diameter**2) / 4.0
        transverse = mass * (3.0 * r2 + length**2) / 12.0
        return np.array([mass * r2 / 2.0, transverse, transverse])

    def parameters(self) -> dict[str, float]:
        """The defining dimensions, m."""
        return {"outer_diameter": self.outer_diameter, "inner_diameter": self.inner_diameter}


Section = Rectangular | Circular | Tube

"""A flexible link: a beam discretized into rigid segments, with payload and damping (SI units)."""

from __future__ import annotations

import numbers
import re
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from flexchain.description.actuator import PD, pd_tuple
from flexchain.description.beam import Beam
from flexchain.description.nonuniform import (
    AnyBeam,
    SteppedBeam,
    TaperedBeam,
    cell_rigidity,
    rigidity,
    stretches,
)
from flexchain.errors import FlexchainError, SpecError
from flexchain.units import STANDARD_GRAVITY
from flexchain.validation import (
    boolean,
    choice,
    derived,
    finite_product,
    gravity_vector,
    inertia_tensor,
    non_negative,
    positive_int,
)

__all__ = ["FlexibleLink", "Hub", "LAYOUTS", "PLANES", "BENDINGS", "Layout", "Plane", "Bending"]

Layout = Literal["hencky", "uniform"]
Plane = Literal["vertical", "lateral"]
Bending = Literal["planar", "spatial"]
#: Deformation models: "planar" (one bending joint per node) or "spatial" (both bendings and
#: torsion at every node, optionally axial stretch).
BENDINGS: tuple[str, ...] = ("planar", "spatial")
#: The joint layouts: "hencky" (joints at (i - 1/2)L/N, the ends half a cell long) or
#: "uniform" (the seed paper's: the first joint at the clamp, N equal segments).
LAYOUTS: tuple[str, ...] = ("hencky", "uniform")
#: Bending planes: "vertical" (x-z plane, joints about y, E·I_y), "lateral" (x-y, about z, E·I_z).
PLANES: tuple[str, ...] = ("vertical", "lateral")
#: Joint axis of each bending plane, and of each hub axis name.
AXES: dict[str, tuple[float, float, float]] = {"vertical": (0.0, 1.0, 0.0),
                                               "lateral": (0.0, 0.0, 1.0),
                                               "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class Hub:
    """A driven hub: an actuated revolute joint at the root of the link, the beam clamped to it.

    Parameters
    ----------
    inertia : float
        Rotational inertia of the hub (motor rotor, gearing, clamp) about its axis, kg·m².
    axis : {"z", "y"}
        ``"z"`` (vertical axis): a horizontal slewing arm, which bends in the lateral plane;
        ``"y"``: a vertical arm, which bends in the vertical plane.
    damping : float
        Viscous friction of the hub bearing, N·m·s/rad.
    """

    inertia: float
    axis: Literal["z", "y"] = "z"
    damping: float = 0.0

    def __post_init__(self) -> None:
        j = non_negative("hub.inertia", self.inertia)
        derived("hub.inertia", self.inertia, j / 2.0,
                "the drum's transverse moments j/2 (kg·m²)", zero=True)
        object.__setattr__(self, "inertia", j)
        if not isinstance(self.axis, str) or self.axis not in ("z", "y"):
            raise SpecError("hub.axis", self.axis, "'z' (slewing arm) or 'y' (vertical arm)")
        object.__setattr__(self, "damping", non_negative("hub.damping", self.damping))

    def parameters(self) -> dict[str, Any]:
        """The defining parameters (SI units)."""
        return {"inertia": self.inertia, "axis": self.axis, "damping": self.damping}

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class FlexibleLink:
    """A beam clamped at its root, discretized into rigid segments joined by elastic joints.

    Parameters
    ----------
    beam : Beam, SteppedBeam or TaperedBeam
        The beam (length m, section, E Pa, ρ kg/m³); a stepped or tapered beam gives each joint
        the stiffness of the beam length it stands for (see
        :mod:`flexchain.description.nonuniform`).
    segments : int
        Number N of elastic joints (and of full-length rigid segments), >= 1.
    layout : {"hencky", "uniform"}
        ``"hencky"`` (default): joints at x_i = (i − ½)·L/N, half-length pieces at the clamp and
        the tip; tip-load error −1/(4N²). ``"uniform"`` (the seed paper's): a joint at the start
        of each of N equal segments, the first at the clamp; tip-load ratio (N+1)(2N+1)/(2N²).
    tip_mass : float
        Point payload at the free end, kg.
    tip_inertia : sequence of float, optional
        Payload inertia about its centre, kg·m²: three principal values (Ixx, Iyy, Izz), or six
        (Ixx, Iyy, Izz, Ixy, Ixz, Iyz), or a 3×3 matrix. Must be that of a body: symmetric,
        each principal moment at most the sum of the other two (so positive semi-definite).
    damping_ratio : float, optional
        Modal damping ratio ζ of the first bending mode, dimensionless, in [0, 10). Turned into
        stiffness-proportional joint damping d_i = β·k_i with β = 2ζ/ω₁, ω₁ being the first
        mode of the model the link ends up in as :meth:`flexchain.FlexModel.modes` gives it by
        default (``actuated="locked"``: driven joints held, straight, no gravity). On its own
        (clamped, or with its ``hub`` held; also attached to a robot) that is the link's first
        bending mode with its payload; in an :class:`~flexchain.description.arm.Arm` it is the
        arm's lowest mode in which this link stores more than half the strain energy (a
        warning names the mode used when none does). Mode i then has ζ_i = β·ω_i/2. With a
        hub left free (``actuated="free"``, a torque-controlled simulation) D = βK still holds
        on every coordinate (the hub has no spring), so its first flexible mode, stiffer, has
        exactly ζ·ω_free/ω₁, plus d·φ_hub²/(2ω_free) to first order with a ``hub.damping`` d
        (φ the mass-normalised mode). Measured on the README's slewing link (a 0.5 m steel strip,
        1 mm × 80 mm, hub 5e-3 kg·m², N = 50, ζ = 0.02): held 3.262 Hz at 0.0200, free
        7.528 Hz at 0.0462; with a 0.1 kg payload 2.153 / 6.424 Hz, 0.0597 free; with 1 kg
        0.869 / 5.647 Hz, 0.130 free. For ζ on the free mode, give ζ·ω₁/ω_free (both from
        :meth:`flexchain.FlexModel.modes`).
    joint_damping : float or sequence of float, optional
        Viscous damping of every elastic joint (one value) or of each joint (N values), N·m·s/rad.
        Exclusive with ``damping_ratio``.
    name_prefix : str
        Prefix of every link and joint name in the URDF (``"forearm_"`` gives ``forearm_j3``).
    plane : {"vertical", "lateral"}
        Bending plane: ``"vertical"`` (default; x-z, joints about y, stiffness E·I_y/l) or
        ``"lateral"`` (x-y, joints about z, E·I_z/l).
    hub : Hub, optional
        A driven hub at the root (an actuated joint); ``None`` clamps the beam to the world.
    bending : {"planar", "spatial"}
        ``"planar"`` (default): one bending joint per node, in ``plane``. ``"spatial"``: at every
        node three consecutive revolute joints with coincident origins, bending about y
        (E·I_y/l), bending about z (E·I_z/l) and torsion about x (G·J/l), so the link bends both
        ways and twists; ``plane`` is then ignored.
    axial : bool
        Add an axial-stretch prismatic joint (stiffness E·A/l, N/m) at every node (default off).
    actuators : sequence of PD
        PD actuators (on the hub, ``{name_prefix}hub``) that :func:`flexchain.build` puts on the
        model (:attr:`FlexModel.actuators`); not written to the URDF.
    gravity : sequence of 3 float, optional
        Gravity (gx, gy, gz) in the base frame, m/s², that :func:`flexchain.build` gives the
        model (default None: (0, 0, −9.80665)); not written to the URDF, which has no gravity.
        Give an arm's on the :class:`~flexchain.description.arm.Arm`, a robot's to
        ``MountResult.load(gravity=...)`` (:func:`flexchain.attach`, :func:`flexchain.splice`).
    """

    beam: AnyBeam
    segments: int = 10
    layout: Layout = "hencky"
    tip_mass: float = 0.0
    tip_inertia: tuple[float, float, float, float, float, float] | None = None
    damping_ratio: float | None = None
    joint_damping: float | tuple[float, ...] | None = None
    name_prefix: str = ""
    plane: Plane = "vertical"
    hub: Hub | None = None
    bending: Bending = "planar"
    axial: bool = False
    actuators: tuple[PD, ...] = field(default=(), repr=False)
    gravity: tuple[float, float, float] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.beam, (Beam, SteppedBeam, TaperedBeam)):
            raise SpecError("beam", self.beam, "a flexchain.Beam, SteppedBeam or TaperedBeam")
        choice("bending", self.bending, BENDINGS)
        object.__setattr__(self, "axial", boolean("axial", self.axial))
        object.__setattr__(self, "actuators", pd_tuple("actuators", self.actuators))
        if self.gravity is not None:
            object.__setattr__(self, "gravity", gravity_vector(self.gravity))
        object.__setattr__(self, "segments", positive_int("segments", self.segments))
        choice("layout", self.layout, LAYOUTS)
        object.__setattr__(self, "tip_mass", non_negative("tip_mass", self.tip_mass))
        if self.tip_inertia is not None:
            object.__setattr__(self, "tip_inertia",
                               inertia_tensor("tip_inertia", self.tip_inertia))
        if self.damping_ratio is not None and self.joint_damping is not None:
            raise SpecError("joint_damping", self.joint_damping,
                            "None when damping_ratio is given (give one of the two)")
        if self.damping_ratio is not None:
            zeta = non_negative("damping_ratio", self.damping_ratio)
            if zeta >= 10.0:
                raise SpecError("damping_ratio", self.damping_ratio, "a number in [0, 10)")
            object.__setattr__(self, "damping_ratio", zeta)
        if self.joint_damping is not None:
            object.__setattr__(self, "joint_damping", self._check_joint_damping())
        if not isinstance(self.name_prefix, str) or (
                self.name_prefix and not _NAME.match(self.name_prefix)):
            raise SpecError("name_prefix", self.name_prefix,
                            "'' or a name of letters, digits, '_', '-', '.' not starting with a "
                            "digit")
        choice("plane", self.plane, PLANES)
        if self.hub is not None and not isinstance(self.hub, Hub):
            raise SpecError("hub", self.hub, "None or a flexchain.Hub")
        _check_scale(self)
        if (self.hub is not None and self.hub.inertia == 0.0 and self.layout == "uniform"
                and (AXES[self.hub.axis] == self.bending_axis or self.bending == "spatial")):
            raise SpecError("hub.inertia", 0.0, "> 0 with the uniform layout, whose first joint "
                            "sits on the hub axis (or use the hencky layout)")

    def _check_joint_damping(self) -> float | tuple[float, ...]:
        value = self.joint_damping
        if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
            return non_negative("joint_damping", value)
        if isinstance(value, (str, bytes)):
            raise SpecError("joint_damping", value,
                            "a number >= 0 or a sequence of `segments` numbers >= 0, N·m·s/rad")
        try:
            values = tuple(value)  # type: ignore[arg-type]
        except (TypeError, ValueError, OverflowError):
            raise SpecError("joint_damping", value,
                            "a number >= 0 or a sequence of `segments` numbers >= 0") from None
        if len(values) != self.segments:
            raise SpecError("joint_damping", value,
                            f"a sequence of segments = {self.segments} numbers >= 0 "
                            f"(got {len(values)})")
        return tuple(non_negative(f"joint_damping[{i}]", d) for i, d in enumerate(values))

    # -- derived ---------------------------------------------------------------------------------
    @property
    def spacing(self) -> float:
        """Distance l = L/N between neighbouring joints, m."""
        return self.beam.length / self.segments

    @property
    def bending_axis(self) -> tuple[float, float, float]:
        """Axis of the elastic joints: y for vertical bending, z for lateral bending."""
        return AXES[self.plane]

    @property
    def uniform_beam(self) -> bool:
        """True for a uniform (prismatic) :class:`Beam`, False for a stepped or tapered one."""
        return isinstance(self.beam, Beam)

    def _uniform_beam(self, what: str) -> Beam:
        if not isinstance(self.beam, Beam):
            raise FlexchainError(f"{what} varies along a non-uniform link; use "
                                 "joint_stiffnesses()")
        return self.beam

    @property
    def flexural_rigidity(self) -> float:
        """E·I about the bending axis (E·I_y vertical, E·I_z lateral), N·m² (uniform beams)."""
        beam = self._uniform_beam("flexural_rigidity")
        return beam.EI if self.plane == "vertical" else beam.EI_z

    @property
    def joint_stiffness(self) -> float:
        """Bending stiffness k = E·I/l of every elastic joint, N·m/rad (uniform beams)."""
        return self.flexural_rigidity / self.spacing

    def cells(self) -> tuple[np.ndarray, np.ndarray]:
        """Start and end (m) of the beam length each joint stands for: [x_i − l/2, x_i + l/2]
        for the Hencky layout, [x_i, x_i + l] for the uniform one; they tile [0, L]."""
        ell = self.spacing
        start = self.joint_positions() - (0.5 * ell if self.layout == "hencky" else 0.0)
        return start, start + ell

    def joint_stiffnesses(self, kind: str = "bend") -> np.ndarray:
        """Stiffness of each node's joint of one kind, shape (N,).

        Parameters
        ----------
        kind : {"bend", "bend_y", "bend_z", "torsion", "axial"}
            ``"bend"`` is the bending plane's (about y for ``plane="vertical"``). Bending and
            torsion in N·m/rad, axial in N/m.

        Returns
        -------
        numpy.ndarray
            k_i = R_i / l with R_i the cell rigidity of
            :func:`flexchain.description.nonuniform.cell_rigidity` (the compliance average
            l / ∫ ds/X over the cell; E·I/l for a uniform beam).
        """
        if kind == "bend":
            kind = "bend_y" if self.plane == "vertical" else "bend_z"
        if kind not in ("bend_y", "bend_z", "torsion", "axial"):
            raise SpecError("kind", kind, "'bend', 'bend_y', 'bend_z', 'torsion' or 'axial'")
        ell = self.spacing
        a, b = self.cells()
        return np.array([cell_rigidity(self.beam, float(lo), float(hi), kind) / ell
                         for lo, hi in zip(a, b, strict=True)])

    @property
    def total_mass(self) -> float:
        """Beam mass plus payload, kg."""
        return self.beam.mass + self.tip_mass

    def joint_positions(self) -> np.ndarray:
        """Positions x_i of the elastic joints along the undeformed beam, m (shape (N,))."""
        n, ell = self.segments, self.spacing
        i = np.arange(n, dtype=float)
        return (i + 0.5) * ell if self.layout == "hencky" else i * ell

    def metadata(self) -> dict[str, Any]:
        """The defining parameters as stored in the URDF's flexchain element (SI units)."""
        return {
            "name_prefix": self.name_prefix,
            "segments": self.segments,
            "layout": self.layout,
            "tip_mass": self.tip_mass,
            "tip_inertia": self.tip_inertia,
            "damping_ratio": self.damping_ratio,
            "joint_damping": self.joint_damping,
            "plane": self.plane,
            "hub": None if self.hub is None else self.hub.parameters(),
            "bending": self.bending,
            "axial": self.axial,
            "beam": self.beam.parameters(),
        }


_STIFFNESS = {"bend_y": "the joint stiffness E·I_y/l (N·m/rad, l = L/N)",
              "bend_z": "the joint stiffness E·I_z/l (N·m/rad, l = L/N)",
              "torsion": "the joint stiffness G·J/l (N·m/rad, l = L/N)",
              "axial": "the joint stiffness E·A/l (N/m, l = L/N)"}


def _check_scale(link: FlexibleLink) -> None:
    """Refuse a link whose chain would hold a joint stiffness, a piece mass or inertia that is
    not a finite normal float64 > 0, or a payload whose weight or inertia about the root
    overflows.

    A uniform beam is checked on the very numbers of its chain (its shortest and longest
    pieces); a stepped or tapered one on each uniform stretch (a taper's two ends) with those
    piece lengths, which bound the chain's numbers.
    """
    n, layout, beam = link.segments, link.layout, link.beam
    spacing = derived("segments", n, beam.length / n, "the joint spacing l = L/N (m)")
    pieces = ((0.5 * spacing, "a half piece, l/2 long,"), (spacing, "a piece l long")) \
        if layout == "hencky" else ((spacing, "a piece l long"),)
    kinds = ([("bend_y" if link.plane == "vertical" else "bend_z")] if link.bending == "planar"
             else ["bend_y", "bend_z", "torsion"]) + (["axial"] if link.axial else [])
    axis = 1 if link.plane == "vertical" else 2
    heaviest = 0.0                  # the largest ρ·A, kg/m: ρ·A·L bounds the beam's mass
    for sec, e, g, rho in stretches(beam):
        heaviest = max(heaviest, rho * sec.area)
        k_max = 0.0
        for kind in kinds:
            k = rigidity(sec, e, g, kind) / spacing
            derived("segments", n, k, _STIFFNESS[kind])
            k_max = max(k_max, k)
        for ell, piece in pieces:
            mass = rho * sec.area * ell
            derived("segments", n, mass, f"the mass ρ·A·l of {piece} (kg)")
            derived("segments", n, mass * mass, f"the squared mass of {piece} (kg²), a product "
                    "the dynamics form when they join two bodies")
            inertia = sec.piece_inertia(mass, ell)
            for which, value in zip(("Ixx", "Iyy", "Izz"), inertia, strict=True):
                derived("segments", n, value, f"the inertia {which} of {piece} (kg·m²)")
            finite_product("youngs_modulus", e, k_max / float(inertia[axis]),
                           "the ratio k/I of joint stiffness to piece inertia, a bound of the "
                           "squared natural frequency (rad²/s²)")
    m, length = link.tip_mass, beam.length
    for quantity, what in ((m * STANDARD_GRAVITY, "the payload's weight m·g (N)"),
                           (m * STANDARD_GRAVITY * length,
                            "the payload's weight moment m·g·L about the root (N·m)"),
                           (m * length * length,
                            "the payload's inertia about the root m·L² (kg·m²)"),
                           (m / beam.density, "the payload's drawn volume m/ρ (m³)"),
                           ((heaviest * length + m) * (heaviest * length + m),
                            "the squared mass of the link (kg²), a product the dynamics form "
                            "when they join two bodies")):
        finite_product("tip_mass", m, quantity, what)
    if link.tip_inertia is not None:
        trace = sum(link.tip_inertia[:3])
        finite_product("tip_inertia", link.tip_inertia, trace + m * length * length,
                       "the payload's inertia about the root (kg·m²)")

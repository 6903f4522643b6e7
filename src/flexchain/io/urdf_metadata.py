"""flexchain's metadata in a URDF read back: the FlexibleLink and Arm specs it was written from.

The ``<flexchain>`` element holds each flexible link's beam (uniform, stepped or tapered; SI
units), segments, layout and payload, and an arm's layout; the specs are rebuilt from it and
checked against the springs (N·m/rad) the joints carry.
"""

from __future__ import annotations

import math
from typing import Any

from lxml import etree

from flexchain.chain import discretize
from flexchain.description.beam import Beam
from flexchain.description.link import FlexibleLink, Hub
from flexchain.description.nonuniform import SteppedBeam, beam_from_parameters
from flexchain.errors import SpecError, URDFError

__all__ = ["check_metadata", "link_spec", "arm_spec"]


def check_metadata(specs: tuple[FlexibleLink, ...], arm: Any, stiffness: dict[str, float],
                    movable: list[str]) -> None:
    """Refuse flexchain metadata that disagrees with the springs it describes.

    The recorded spec (the arm, else every flexible link) is discretized again (pure NumPy,
    no URDF): its elastic joints must be the file's springs, name for name, with the same
    stiffness to 1e-9 relative (the file stores numbers with ``repr``). Otherwise the model
    would be described, and compared against beam theory, as something it is not.
    """
    if not specs and arm is None:
        return
    in_arm = set() if arm is None else {lk.name_prefix for lk in arm.flexible_links}
    try:
        chains = [discretize(arm)] if arm is not None else []
        chains += [discretize(s) for s in specs if s.name_prefix not in in_arm]
    except (SpecError, ValueError) as exc:
        raise URDFError(f"invalid flexchain metadata: {exc}") from None
    expected = {j.name: j.stiffness for c in chains for j in c.elastic_joints}
    segments = "+".join(str(spec.segments) for spec in specs) or "?"
    if len(expected) != len(stiffness):
        raise URDFError(f"flexchain metadata segments = {segments} describes {len(expected)} "
                        f"springs, the file has {len(stiffness)} springs; fix or remove the "
                        "<flexchain> element")
    for name, k in expected.items():
        if name not in stiffness:
            raise URDFError(f"flexchain metadata (segments = {segments}) names joint {name!r}, "
                            "which has no spring in the file; fix or remove the <flexchain> "
                            "element")
        if not math.isclose(stiffness[name], k, rel_tol=1e-9):
            raise URDFError(f"springStiffness of joint {name!r} = {stiffness[name]!r} disagrees "
                            f"with the flexchain metadata ({k!r}); fix or remove the "
                            "<flexchain> element")


def _hub_spec(el: etree._Element | None) -> Hub | None:
    if el is None:
        return None
    return Hub(inertia=float(el.get("inertia", "nan")),
               axis=el.get("axis", ""),
               damping=float(el.get("damping", "0")))


def _beam_spec(el: etree._Element) -> Any:
    """The beam of a <flexible_link>: <beam>, <stepped_beam> of <beam>s, or <tapered_beam>."""
    beam_el, stepped, tapered = el.find("beam"), el.find("stepped_beam"), el.find("tapered_beam")
    if stepped is not None:
        return SteppedBeam(tuple(Beam.from_parameters(dict(b.attrib))
                                 for b in stepped.findall("beam")))
    if tapered is not None:
        params: dict[str, Any] = dict(tapered.attrib)
        for end in ("root", "tip"):
            end_el = tapered.find(end)
            if end_el is None:
                raise URDFError(f"<tapered_beam> metadata without a <{end}> element")
            params[end] = dict(end_el.attrib)
        return beam_from_parameters(params)
    if beam_el is None:
        raise URDFError("<flexible_link> metadata without a <beam> element")
    return Beam.from_parameters(dict(beam_el.attrib))


def link_spec(el: etree._Element) -> FlexibleLink:
    """The :class:`FlexibleLink` a ``<flexible_link>`` metadata element describes."""
    try:
        beam = _beam_spec(el)
        opt = el.attrib
        joint_damping: Any = None
        if "joint_damping" in opt:
            joint_damping = float(opt["joint_damping"])
        elif "joint_damping_per_joint" in opt:
            joint_damping = tuple(float(v) for v in opt["joint_damping_per_joint"].split())
        return FlexibleLink(
            beam,
            segments=int(opt.get("segments", "0")),
            layout=opt.get("layout", ""),
            tip_mass=float(opt.get("tip_mass", "0")),
            tip_inertia=(tuple(float(v) for v in opt["tip_inertia"].split())  # type: ignore[arg-type]
                         if "tip_inertia" in opt else None),
            damping_ratio=float(opt["damping_ratio"]) if "damping_ratio" in opt else None,
            joint_damping=joint_damping,
            name_prefix=opt.get("name_prefix", ""),
            plane=opt.get("plane", "vertical"),
            hub=_hub_spec(el.find("hub")),
            bending=opt.get("bending", "planar"),
            axial=opt.get("axial", "false") == "true",
        )
    except (SpecError, ValueError, KeyError, TypeError) as exc:
        raise URDFError(f"invalid flexchain metadata: {exc}") from None


def _floats(text: str | None) -> tuple[float, ...]:
    return tuple(float(v) for v in (text or "").split())


def arm_spec(el: etree._Element, flexible: tuple[FlexibleLink, ...]) -> Any:
    """The :class:`~flexchain.description.arm.Arm` an ``<arm>`` metadata element describes."""
    from flexchain.description.arm import Arm, DrivenJoint, RigidLink

    by_prefix = {lk.name_prefix: lk for lk in flexible}
    parts: list[Any] = []
    try:
        for child in el:
            a = child.attrib
            if child.tag == "driven_joint":
                parts.append(DrivenJoint(
                    name=a["name"], axis=_floats(a.get("axis")), lower=float(a["lower"]),
                    upper=float(a["upper"]), effort=float(a["effort"]),
                    velocity=float(a["velocity"]), rotor_inertia=float(a["rotor_inertia"]),
                    gear_ratio=float(a["gear_ratio"]), damping=float(a["damping"])))
            elif child.tag == "rigid_link":
                parts.append(RigidLink(name=a["name"], length=float(a["length"]),
                                       mass=float(a["mass"]), radius=float(a["radius"]),
                                       com=_floats(a.get("com")),  # type: ignore[arg-type]
                                       inertia=_floats(a.get("inertia"))))  # type: ignore[arg-type]
            elif child.tag == "flexible":
                parts.append(by_prefix[a.get("name_prefix", "")])
        inertia = el.get("payload_inertia")
        return Arm(tuple(parts), payload_mass=float(el.get("payload_mass", "0")),
                   payload_inertia=None if inertia is None else _floats(inertia),  # type: ignore[arg-type]
                   name=el.get("name", "flexchain_arm"),
                   name_prefix=el.get("name_prefix", ""))
    except (SpecError, ValueError, KeyError, TypeError) as exc:
        raise URDFError(f"invalid flexchain arm metadata: {exc}") from None

"""Mimic joints of a URDF: found, and stated when a FlexModel treats them as independent.

A ``<mimic joint="a" multiplier="m" offset="c"/>`` element says that a joint follows another,
q = m·q_a + c (rad or m). Pinocchio parses it only when asked (``buildModelFromXML(...,
mimic=True)``, since Pinocchio 3.4, stack-of-tasks/pinocchio PR #2441); the mimicking joint then
has no coordinate of its own (nv < nv_extended), which flexchain's models, built on one
coordinate per movable joint, do not support. :class:`~flexchain.FlexModel` therefore builds the
model without the mimic relations, so the mimicking joint is an independent coordinate; it says
so with a :class:`MimicJointWarning` naming the joints. The URDF text itself keeps ``<mimic>``,
so other tools still see the relation.
"""

from __future__ import annotations

import warnings

from .urdf_read import _parse

__all__ = ["MimicJointWarning", "mimic_joints", "warn_mimic"]


class MimicJointWarning(UserWarning):
    """A URDF's mimic joints are treated as independent joints by the FlexModel."""


def mimic_joints(text: str) -> dict[str, str]:
    """The mimicking joints of a URDF text, each mapped to the joint it mimics."""
    if "mimic" not in text:
        return {}
    root = _parse(text)
    out: dict[str, str] = {}
    for joint in root.iter("joint"):
        el = joint.find("mimic")
        if el is not None:
            out[str(joint.get("name"))] = str(el.get("joint"))
    return out


def warn_mimic(text: str, stacklevel: int = 3) -> dict[str, str]:
    """Warn (:class:`MimicJointWarning`) if the URDF has mimic joints; return them."""
    found = mimic_joints(text)
    if found:
        pairs = ", ".join(f"{name!r} (mimics {other!r})" for name, other in found.items())
        warnings.warn(f"the URDF has mimic joints that this FlexModel treats as independent "
                      f"coordinates, not following the joint they mimic: {pairs}; give them "
                      "equal commands yourself, or remove them from the file",
                      MimicJointWarning, stacklevel=stacklevel)
    return found

"""The chain of an :class:`~flexchain.description.arm.Arm`: its links' chains joined by driven
joints."""

from __future__ import annotations

import math

from flexchain.chain.chain import Body, Chain, Joint, Visual, append_link
from flexchain.description.arm import BASE_LINK, TOOL_FRAME, Arm, DrivenJoint, RigidLink
from flexchain.description.link import FlexibleLink

__all__ = ["discretize_arm"]


def discretize_arm(arm: Arm) -> Chain:
    """The chain of an arm: bodies and joints, base outwards.

    Every driven joint ``name`` drives a massless body ``{name}_out`` to which the next link is
    fixed; a rigid link is the body ``{name}``; a flexible link gives its bodies and elastic
    joints as in :func:`flexchain.chain.chain.discretize` (``{prefix}clamp`` … ``{prefix}tip``); the
    end of the last link carries the body ``tool`` with the payload. The base, the tool and
    the materials are prefixed with the arm's ``name_prefix``.
    """
    p = arm.name_prefix
    base, tool = f"{p}{BASE_LINK}", f"{p}{TOOL_FRAME}"
    bodies: list[Body] = [Body(base, visuals=(Visual("box", (0.04, 0.04, 0.04),
                                                     (-0.02, 0.0, 0.0),
                                                     material=f"{p}flexchain_clamp",
                                                     collision=False),))]
    joints: list[Joint] = []
    at, origin = base, (0.0, 0.0, 0.0)
    for part in arm.parts:
        if isinstance(part, DrivenJoint):
            child = f"{part.name}_out"
            bodies.append(Body(child))
            joints.append(Joint(part.name, at, child, origin, "actuated", axis=part.axis,
                                damping=part.damping, lower=part.lower, upper=part.upper,
                                effort=part.effort, velocity=part.velocity,
                                armature=part.armature))
            at, origin = child, (0.0, 0.0, 0.0)
        elif isinstance(part, RigidLink):
            vis = Visual("cylinder", (part.radius, part.length), (part.length / 2, 0.0, 0.0),
                         (0.0, math.pi / 2, 0.0), material=f"{p}flexchain_clamp")
            bodies.append(Body(part.name, part.mass, part.com, part.inertia,  # type: ignore[arg-type]
                               (vis,), part.length))
            joints.append(Joint(f"{part.name}_fixed", at, part.name, origin, "fixed"))
            at, origin = part.name, (part.length, 0.0, 0.0)
        else:
            at = append_link(part, bodies, joints, at, origin)
            origin = (0.0, 0.0, 0.0)
    inertia = arm.payload_inertia if arm.payload_inertia is not None else (0.0,) * 6
    visuals: tuple[Visual, ...] = ()
    if arm.payload_mass > 0:
        radius = max((3 * arm.payload_mass / (4 * math.pi * 7850.0)) ** (1 / 3), 0.005)
        visuals = (Visual("sphere", (radius,), material=f"{p}flexchain_payload",
                           collision=False),)
    bodies.append(Body(tool, arm.payload_mass, (0.0, 0.0, 0.0), inertia, visuals))
    joints.append(Joint(f"{tool}_fixed", at, tool, origin, "fixed"))
    flex = tuple(lk for lk in arm.parts if isinstance(lk, FlexibleLink))
    return Chain(name=arm.name, bodies=tuple(bodies), joints=tuple(joints), tip_frame=tool,
                 links=flex, arm=arm)
